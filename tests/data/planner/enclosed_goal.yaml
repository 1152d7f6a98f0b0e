# robot1's goal sits inside a ring of four rectangles: no path exists (planner exit 3).
name: enclosed-goal
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 5.0}
obstacles:
  - {type: rectangle, min: [2.5, 2.5], max: [4.0, 2.7]}
  - {type: rectangle, min: [2.5, 3.8], max: [4.0, 4.0]}
  - {type: rectangle, min: [2.5, 2.5], max: [2.7, 4.0]}
  - {type: rectangle, min: [3.8, 2.5], max: [4.0, 4.0]}
robots:
  - {name: robot1, start: [1.0, 1.0], goal: [3.25, 3.25]}
