# Piston kinematics at one crank angle: an input of the ring-pack node.
# Paired with the CylinderPressure sample of the same header.stamp.

std_msgs/Header header

# Crank angle, rad. 0 = TDC at the start of intake; 4*pi per four-stroke cycle.
float64 crank_angle

# Engine (crankshaft) speed, rad/s.
float64 engine_speed

# Piston displacement from TDC, m, positive towards the crankshaft.
float64 position

# Piston velocity, m/s, positive towards the cylinder head.
float64 velocity

# Piston acceleration, m/s^2, positive towards the cylinder head.
float64 acceleration

# Piston secondary tilt, rad; 0 where unknown.
float64 tilt
