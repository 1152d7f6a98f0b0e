# Consecutive step records of the whole fleet in one message, published by sim_node on /mrnav/fleet_steps
# (reliable, volatile, depth 2000) while anyone subscribes it: the records made since the previous batch go
# out with each /mrnav/sim_status (every status_every steps, at a pause, when the simulator idles or stops).
# For observers that need every record but not each one at once (a launcher in a split graph: its progress
# and report), so that they take one message per status instead of one per step. Each element is exactly the
# FleetStep that /mrnav/fleet_step carries for that step, in step order.
FleetStep[] steps
