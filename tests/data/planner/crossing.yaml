# Two robots whose straight paths cross at (3, 3) at the same time: the second one must wait.
name: crossing
workspace: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 6.0}
robots:
  - {name: robot1, start: [1.0, 3.0], goal: [5.0, 3.0]}
  - {name: robot2, start: [3.0, 1.0], goal: [3.0, 5.0]}
