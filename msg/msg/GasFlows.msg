# Gas mass flow through every gas path of the ring pack, plus the blowby and reverse-flow summary,
# at one input sample. One message carries both so a plot of the paths and of blowby share stamps.

# Stamp of the input sample this output belongs to.
std_msgs/Header header

# Crank angle of that input sample, rad.
float64 crank_angle

# Gas path names (ring gaps and flank channels), top to bottom, e.g. "gap_1", "upper_flank_1".
string[] path_names

# Mass flow through each path, kg/s, positive downwards (from the region above to the region
# below). Whole circumference.
float64[] mass_flow

# Blowby: the mass flow into the crankcase, kg/s (negative when gas flows back out of it).
float64 blowby_mass_flow

# Blowby mass accumulated since the start of the current engine cycle, kg.
float64 blowby_cycle_total

# Instantaneous blowby as a volume flow at 0 degC and 1 atm (101325 Pa), L/min.
float64 blowby_l_per_min

# Reverse flow: the mass flow from the ring pack back into the cylinder, kg/s (>= 0).
float64 reverse_flow_mass_flow

# Reverse-flow mass accumulated since the start of the current engine cycle, kg.
float64 reverse_flow_cycle_total
