# State of one robot's trajectory-tracking controller, published on
# /<robot>/controller_status (reliable, transient local, depth 1) whenever the
# state changes and once per second of simulated time otherwise (not sooner than
# 0.25 s of wall time after the last status: the controller's status_wall_period).

uint8 WAITING_FOR_PLAN=0   # no valid plan received yet; commands are zero
uint8 HOLDING=1            # plan received, before its start time; commands are zero
uint8 TRACKING=2           # following the timed reference
uint8 HOMING=3             # reference finished, closing the last distance to the goal
uint8 GOAL_REACHED=4       # within goal tolerance; commands are zero
uint8 FAULT=5              # bad plan, bad odometry or model failed to load; commands are zero

std_msgs/Header header
uint8 state
# Fraction of the timed reference already passed, 0..1.
float64 progress
# Euclidean distance from the robot to the plan's goal [m]; NaN before the first odometry.
float64 distance_to_goal
# Human-readable reason for the current state (empty when there is nothing to say).
string message
