# The wheel commands of several robots in one message, sent by a container's step bridge
# (mrnav_sim.ros.step_bridge) from the controllers of a split graph to the simulator in another process,
# instead of one /<robot>/wheel_cmd message per robot. Published on /mrnav/bridge/wheel_cmd (reliable,
# volatile, depth 100); the receiving bridge hands each row to the simulator as the
# mrnav_msgs/WheelVelocities the controller published. Array fields are indexed like robot_names.

# header.stamp: the newest row's stamp.
std_msgs/Header header
string[] robot_names
# Each command's header.stamp (the odometry stamp it answers) and header.frame_id ("<robot>/base_link").
int32[] stamp_sec
uint32[] stamp_nanosec
string[] frame_ids
# Left and right wheel rim speeds [m/s], positive drives the robot forward.
float64[] left
float64[] right
