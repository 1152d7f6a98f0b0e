# Five pairs of robots swap places through one 0.8 m doorway in a wall at x = 5 m: every robot's goal is the
# start of a robot on the other side. No priority order places it on the robots' own paths (the robot that must
# leave its start meets, head-on, the robot coming to park there), so the planner places it from every robot
# keeping right of its path (fleet/space_time.py, FALLBACK_REORDERS): robots that meet in the door pass each other
# there (0.8 m holds two side by side with 4.6 cm to spare). Without that it plans it in two phases
# (fleet/step_aside.py: every robot first steps aside from its start, then all drive through the door one at a time).
name: doorway-swaps
workspace: {xmin: 0.0, ymin: 0.0, xmax: 10.0, ymax: 6.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: rectangle, min: [4.9, 0.0], max: [5.1, 2.6]}   # the wall below the door
  - {type: rectangle, min: [4.9, 3.4], max: [5.1, 6.0]}   # and above it (door 2.6 to 3.4 m)
robots:
  - {name: w1, start: [1.0, 1.0], goal: [9.0, 5.0]}
  - {name: e1, start: [9.0, 1.0], goal: [1.0, 5.0]}
  - {name: w2, start: [2.0, 2.0], goal: [8.0, 4.0]}
  - {name: e2, start: [8.0, 2.0], goal: [2.0, 4.0]}
  - {name: w3, start: [1.0, 3.0], goal: [9.0, 3.0]}
  - {name: e3, start: [9.0, 3.0], goal: [1.0, 3.0]}
  - {name: w4, start: [2.0, 4.0], goal: [8.0, 2.0]}
  - {name: e4, start: [8.0, 4.0], goal: [2.0, 2.0]}
  - {name: w5, start: [1.0, 5.0], goal: [9.0, 1.0]}
  - {name: e5, start: [9.0, 5.0], goal: [1.0, 1.0]}
