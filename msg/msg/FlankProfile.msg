# The profile along one flank clearance (one ring, one flank), cell by cell from the ID to the OD.
# An element of FlankProfiles (never published alone, so it carries no header of its own).
# All arrays have the same length (the number of cells).

# Ring name from the configuration.
string ring_name

# "upper" or "lower".
string flank

# Radial position of each cell centre, m, measured from the ring's ID towards the OD.
float64[] position

# Clearance (gap height) between the ring flank and the groove flank, m.
float64[] clearance

# Oil volume fraction of the clearance, 0..1 (1 = full of oil).
float64[] oil_fraction

# Oil film thickness, m (clearance * oil_fraction).
float64[] oil_film

# Pressure in the clearance, Pa (absolute).
float64[] pressure
