# The odometry samples of several robots in one message, sent by a container's step bridge
# (mrnav_sim.ros.step_bridge) to the controllers in another process of a split graph (planner and
# simulator on one host, controllers on another) instead of one /<robot>/odom message per robot.
# Published on /mrnav/bridge/odom (reliable, volatile, depth 100); the receiving bridge hands each row to
# the robot's controller as the nav_msgs/Odometry the simulator published (frame "map", child
# "<robot>/base_link", position z, orientation x and y, the other twist components 0, the pose and twist covariances 0 but for the variances below).
# Array fields are indexed like robot_names.

# header.stamp: the newest row's stamp; header.frame_id: "map".
std_msgs/Header header
string[] robot_names
# Each sample's header.stamp (simulated time).
int32[] stamp_sec
uint32[] stamp_nanosec
# pose.pose.position [m], map frame.
float64[] x
float64[] y
# pose.pose.orientation z and w (a yaw about +z).
float64[] qz
float64[] qw
# twist.twist.linear.x [m/s] and twist.twist.angular.z [rad/s], robot frame.
float64[] v
float64[] omega
# pose.covariance's diagonal: x and y [m^2] (index 0 and 7), yaw [rad^2] (index 35); all three empty when every
# row's are 0 (exact odometry).
float64[] var_x
float64[] var_y
float64[] var_yaw
# twist.covariance's diagonal: linear x [(m/s)^2] (index 0), angular z [(rad/s)^2] (index 35); both empty when
# every row's are 0 (no wheel noise).
float64[] var_v
float64[] var_omega
