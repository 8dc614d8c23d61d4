# Gas pressure and gas mass of every region of the ring pack, top to bottom, at one input sample.
# Regions: cylinder, groove_1, land_2, groove_2, land_3, groove_3, crankcase (for a three-ring
# pack; the arrays always have the length of region_names).

# Stamp of the input sample this output belongs to.
std_msgs/Header header

# Crank angle of that input sample, rad.
float64 crank_angle

# Region names, top to bottom.
string[] region_names

# Gas pressure of each region, Pa (absolute).
float64[] pressure

# Gas mass in each region, kg (for the whole circumference).
float64[] gas_mass
