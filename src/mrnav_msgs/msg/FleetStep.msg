# One completed simulation step of the whole fleet, published by sim_node on /mrnav/fleet_step
# (reliable, volatile, depth 2000) right after it advanced from step k to k + 1.
# Array fields are indexed like robot_names. Loggers need only this topic to record a run.

# header.stamp: simulated time k * T of the poses below; header.frame_id: "map".
std_msgs/Header header
uint64 step
string[] robot_names

# Pose of each robot at the start of the step (time k * T) [m, m, rad], map frame.
float64[] x
float64[] y
float64[] yaw

# Wheel rim speeds commanded for this step [m/s]; NaN where no command arrived in time.
float64[] left_cmd
float64[] right_cmd
# Wheel rim speeds actually applied during the step after saturation, watchdog and misses [m/s].
float64[] left_applied
float64[] right_applied

# Pose each robot's odometry reported at the start of the step [m, m, rad], map frame: equal to x, y, yaw
# unless the scenario's disturbances make the odometry drift or add noise (x, y, yaw stay the true pose).
float64[] odom_x
float64[] odom_y
float64[] odom_yaw
