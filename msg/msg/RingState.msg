# The state of one ring in its groove at one instant. An element of RingStates (never published
# alone, so it carries no header of its own).
#
# Sign conventions: axial forces are positive towards the cylinder head (crown); moments are
# positive in the sense of positive twist. Forces and moments are per unit circumference of the
# ring (N/m and N*m/m), acting on the ring.

# Ring name from the configuration (e.g. "top", "second", "oil").
string name

# Axial lift of the ring at its mid-width, m: 0 when the ring's lower flank there lies on the
# nominal groove lower flank (flank tilt, keystone and cuts add to the clearance radius by
# radius: see FlankProfile.clearance).
float64 lift
# Ring twist, rad, positive when the OD edge rises towards the crown.
float64 twist
# d(lift)/dt, m/s.
float64 lift_rate
# d(twist)/dt, rad/s.
float64 twist_rate

# Axial forces, N/m (per unit circumference), positive towards the cylinder head.
# Gas pressure on the upper flank.
float64 force_gas_upper
# Gas pressure on the lower flank.
float64 force_gas_lower
# Asperity (solid) contact on the upper flank.
float64 force_asperity_upper
# Asperity (solid) contact on the lower flank.
float64 force_asperity_lower
# Contact at the upper flank corners (edge contact).
float64 force_corner_upper
# Contact at the lower flank corners (edge contact).
float64 force_corner_lower
# Liner friction on the ring face.
float64 force_friction
# Inertia (minus ring mass per unit circumference times piston acceleration).
float64 force_inertia
# Sum of all the terms above.
float64 force_total

# Moments about the ring's cross-section centroid, N*m/m, positive in the sense of positive twist.
float64 moment_gas_upper
float64 moment_gas_lower
float64 moment_asperity_upper
float64 moment_asperity_lower
# Corner contact, upper and lower together.
float64 moment_corner
# Liner friction on the ring face.
float64 moment_friction
# Gas and oil-film pressure on the ring face (OD).
float64 moment_face
# Elastic torsion of the ring (restoring the static twist).
float64 moment_torsion
# Sum of all the terms above.
float64 moment_total

# Which groove flank the ring touches (bit flags: 3 = both, a twisted ring touching the upper
# flank at one edge and the lower flank at the other).
uint8 CONTACT_NONE=0
uint8 CONTACT_LOWER=1
uint8 CONTACT_UPPER=2
uint8 CONTACT_BOTH=3
uint8 contact

# Clearance between ring and groove flank (m) and oil film thickness in it (m) at the four flank
# corners: tod = top (upper flank) at the OD, tid = top at the ID, bid = bottom (lower flank) at
# the ID, bod = bottom at the OD.
float64 clearance_tod
float64 oil_film_tod
float64 clearance_tid
float64 oil_film_tid
float64 clearance_bid
float64 oil_film_bid
float64 clearance_bod
float64 oil_film_bod
