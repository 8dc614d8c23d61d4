# The forces the ring pack exerts on the piston, for a crank/piston dynamics node.

# Stamp of the input sample this output belongs to.
std_msgs/Header header

# Crank angle of that input sample, rad.
float64 crank_angle

# Total axial friction force of all rings (liner friction transmitted to the piston), N,
# positive towards the cylinder head. Whole circumference.
float64 ring_friction

# Total axial force the rings exert on the piston through the groove flanks, N, positive towards
# the cylinder head. Whole circumference.
float64 ring_axial_force

# Friction power dissipated by all rings at the liner, W (>= 0).
float64 ring_friction_power
