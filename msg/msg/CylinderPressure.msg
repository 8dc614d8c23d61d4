# Cylinder (combustion chamber) gas pressure at one crank angle: an input of the ring-pack node.
# Published by the engine-cycle publisher or by a crank/piston dynamics node; the node pairs it
# with the PistonKinematics sample of the same header.stamp.

# stamp: simulation time of the sample (the node pairs inputs and stamps its outputs with it).
std_msgs/Header header

# Crank angle, rad. 0 = TDC at the start of intake; 4*pi per four-stroke cycle.
float64 crank_angle

# Cylinder gas pressure above the top ring, Pa (absolute).
float64 pressure
