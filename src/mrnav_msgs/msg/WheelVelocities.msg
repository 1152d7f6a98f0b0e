# Wheel rim speed command of one differential-drive robot.
#
# header.stamp is the stamp of the odometry sample this command answers (in
# lockstep simulation the simulator matches commands to steps by this stamp).
# header.frame_id is the robot's base frame, "<robot>/base_link".

std_msgs/Header header

# Left wheel rim speed [m/s], positive drives the robot forward.
float64 left
# Right wheel rim speed [m/s], positive drives the robot forward.
float64 right
