# Three robots inside a 0.6 m corridor (one robot wide) with one bay: a drives east past b and c, who drive west,
# and c must let b by as well (c's goal lies between b and b's goal). No priority order places them in one phase
# (the robot placed first never waits for those after it): c first drives into the bay, then everyone drives on.
name: corridor-three-one-bay
workspace: {xmin: 0.0, ymin: 0.0, xmax: 8.0, ymax: 3.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: rectangle, min: [0.0, 0.0], max: [8.0, 1.2]}     # lower wall of the corridor
  - {type: rectangle, min: [0.0, 1.8], max: [3.5, 3.0]}     # upper wall, left of the bay
  - {type: rectangle, min: [4.5, 1.8], max: [8.0, 3.0]}     # upper wall, right of the bay
  - {type: rectangle, min: [3.5, 2.5], max: [4.5, 3.0]}     # back of the bay (bay 1.0 m x 0.7 m)
robots:
  - {name: a, start: [0.5, 1.5], goal: [7.5, 1.5]}
  - {name: b, start: [7.5, 1.5], goal: [0.5, 1.5]}
  - {name: c, start: [6.5, 1.5], goal: [1.5, 1.5]}
