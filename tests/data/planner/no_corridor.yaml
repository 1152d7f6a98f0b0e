# A wall of obstacles across the workspace leaves a 0.3 m gap, narrower than 2 x (radius + clearance) = 0.4 m.
name: no-corridor
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 5.0}
obstacles:
  - {type: rectangle, min: [2.4, 0.0], max: [2.6, 2.35]}
  - {type: polygon, vertices: [[2.4, 2.65], [2.6, 2.65], [2.6, 5.0], [2.4, 5.0]]}
robots:
  - {name: robot1, start: [1.0, 2.5], goal: [4.0, 2.5]}
  - {name: robot2, start: [1.0, 4.0], goal: [1.0, 1.0]}
