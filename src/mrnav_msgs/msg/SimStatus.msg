# Per-step health report of the kinematic simulator, published on /mrnav/sim_status.
# Array fields are indexed like robot_names.

std_msgs/Header header
# Simulation step index k; the step's simulated time is k * sample_time.
uint64 step
# Sample time T [s].
float64 sample_time
# "lockstep" or "realtime".
string mode
# True while simulated time advances (false before the start trigger).
bool running

string[] robot_names
# Lockstep steps whose command did not arrive before the wall-clock deadline (cumulative).
uint32[] missed_deadlines
# Steps in which at least one wheel command exceeded the speed limit and was saturated (cumulative).
uint32[] saturated_steps
# Commands rejected (NaN/inf, wrong robot, malformed) (cumulative).
uint32[] rejected_commands
# True while the watchdog holds the robot stopped for stale commands.
bool[] watchdog_stopped
