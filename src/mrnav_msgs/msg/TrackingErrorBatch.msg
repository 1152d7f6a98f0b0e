# The tracking errors of several robots in one message, sent by a container's step bridge
# (mrnav_sim.ros.step_bridge) to bag recorders instead of one /<robot>/tracking_error message per robot.
# Published on /mrnav/bridge/tracking_error (reliable, volatile, depth 100) while anyone subscribes it; the
# recorder writes each row into the bag as the mrnav_msgs/TrackingError the controller published (frame
# "map"). Array fields are indexed like robot_names; the errors are as in TrackingError.

# header.stamp: the newest row's stamp; header.frame_id: "map".
std_msgs/Header header
string[] robot_names
# Each error's header.stamp (the odometry sample it was computed for).
int32[] stamp_sec
uint32[] stamp_nanosec
# Robot frame (Eq. 6) [m, m, rad].
float64[] ex
float64[] ey
float64[] eyaw
# Map frame [m, m, rad].
float64[] ex_map
float64[] ey_map
float64[] eyaw_map
# The reference pose, map frame [m, m, rad].
float64[] x_ref
float64[] y_ref
float64[] yaw_ref
