# Trajectory tracking error of one robot at one sample (paper Eq. 6).
#
# header.stamp: stamp of the odometry sample the error was computed for.
# header.frame_id: "map".
# All errors are reference minus robot.

std_msgs/Header header

# Error in the robot frame (Eq. 6: rotation of the map-frame error by the robot yaw).
# ex: along the robot's heading [m]; ey: to the robot's left [m]; eyaw: heading error [rad], wrapped to [-pi, pi).
float64 ex
float64 ey
float64 eyaw

# Error in the map frame: x_ref - x [m], y_ref - y [m], yaw_ref - yaw [rad] wrapped to [-pi, pi).
float64 ex_map
float64 ey_map
float64 eyaw_map

# Reference pose the robot was compared against, in the map frame [m, m, rad].
float64 x_ref
float64 y_ref
float64 yaw_ref
