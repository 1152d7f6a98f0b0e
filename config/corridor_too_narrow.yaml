# Two robots swapping ends of a 0.6 m corridor (one robot wide) with no bay and no room at its ends: no plan
# exists. The planner exits 3 naming both robots and where they meet; `plan --fleet-plot` draws it.
name: corridor-too-narrow
workspace: {xmin: 0.0, ymin: 0.0, xmax: 8.0, ymax: 2.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: rectangle, min: [0.0, 0.0], max: [8.0, 0.7]}     # lower wall of the corridor
  - {type: rectangle, min: [0.0, 1.3], max: [8.0, 2.0]}     # upper wall
robots:
  - {name: robot1, start: [0.5, 1.0], goal: [7.5, 1.0]}
  - {name: robot2, start: [7.5, 1.0], goal: [0.5, 1.0]}
