# Two robots swap places along the same line: one of them steps aside while the other passes.
name: swap-two-robots
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 3.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
robots:
  - {name: robot1, start: [1.0, 1.5], goal: [4.0, 1.5]}
  - {name: robot2, start: [4.0, 1.5], goal: [1.0, 1.5]}
