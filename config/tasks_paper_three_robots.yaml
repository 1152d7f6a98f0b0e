# A task list for the paper's three robots (config/paper_three_robots.yaml): two tasks per robot.
#   python -m mrnav_sim.bringup --tasks config/tasks_paper_three_robots.yaml
# Each robot starts at its scenario start; a robot's second task starts when its first is reached
# and its `at` [s of simulated time] has come.
- {robot: robot1, goal: [3.0, 2.0]}
- {robot: robot2, goal: [2.8, 6.3]}
- {robot: robot3, goal: [5.8, 4.2], at: 2.0}
- {robot: robot1, goal: [6.0, 1.0]}
- {robot: robot2, goal: [1.0, 6.3], at: 20.0}
- {robot: robot3, goal: [6.2, 6.2, 1.57]}
