# The state of every ring, top to bottom, at one input sample.

# Stamp of the input sample this output belongs to.
std_msgs/Header header

# Crank angle of that input sample, rad (0 = TDC at the start of intake, 4*pi per cycle).
float64 crank_angle

# One entry per ring, from the top ring down.
RingState[] rings
