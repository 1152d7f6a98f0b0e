# A 0.6 m corridor (one robot wide) with a bay on its upper wall: one robot waits in the bay.
name: corridor-passing-bay
workspace: {xmin: 0.0, ymin: 0.0, xmax: 8.0, ymax: 3.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: rectangle, min: [1.2, 0.0], max: [6.8, 1.2]}     # lower wall of the corridor
  - {type: rectangle, min: [1.2, 1.8], max: [3.5, 3.0]}     # upper wall, left of the bay
  - {type: rectangle, min: [4.5, 1.8], max: [6.8, 3.0]}     # upper wall, right of the bay
  - {type: rectangle, min: [3.5, 2.5], max: [4.5, 3.0]}     # back of the bay (bay 1.0 m x 0.7 m)
robots:
  - {name: robot1, start: [0.5, 1.5], goal: [7.5, 1.5]}
  - {name: robot2, start: [7.5, 1.5], goal: [0.5, 1.5]}
