"""Run-time goals of a live fleet (pure cores, no ROS): goal checks, the fleet's current timed plans,
smooth stops, and re-planning one robot against the others' fixed trajectories."""
