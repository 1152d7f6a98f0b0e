# Four robots whose straight paths cross in the middle of an open 6 m x 6 m room with a pillar:
# the planner must coordinate them in time (start delays or re-planning), and the launcher shows it.
name: crossing-four-robots
workspace: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 6.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.2
obstacles:
  - {type: circle, center: [3.0, 3.0], radius: 0.4}
  - {type: rectangle, min: [1.2, 4.4], max: [1.8, 5.0]}
  - {type: polygon, vertices: [[4.3, 1.0], [5.0, 1.2], [4.6, 1.8]]}
robots:
  - {name: west, start: [0.5, 3.6], goal: [5.5, 2.4]}
  - {name: east, start: [5.5, 3.6], goal: [0.5, 2.4]}
  - {name: south, start: [2.4, 0.5], goal: [3.6, 5.5]}
  - {name: north, start: [2.4, 5.5], goal: [3.6, 0.5]}
