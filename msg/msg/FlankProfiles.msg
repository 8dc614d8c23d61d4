# Flank profiles of every ring (upper and lower flank), published on a throttled topic.

# Stamp of the input sample this output belongs to.
std_msgs/Header header

# Crank angle of that input sample, rad.
float64 crank_angle

# Ring by ring from the top, upper flank then lower flank.
FlankProfile[] flanks
