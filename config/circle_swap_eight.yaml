# Eight robots on a 2 m circle, each to the opposite point, around a central pillar.
name: circle-swap-eight
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.8, ymax: 5.8}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: circle, center: [2.9, 2.9], radius: 0.5}
robots:
  - {name: robot1, start: [4.9, 2.9], goal: [0.9, 2.9]}
  - {name: robot2, start: [4.3142, 4.3142], goal: [1.4858, 1.4858]}
  - {name: robot3, start: [2.9, 4.9], goal: [2.9, 0.9]}
  - {name: robot4, start: [1.4858, 4.3142], goal: [4.3142, 1.4858]}
  - {name: robot5, start: [0.9, 2.9], goal: [4.9, 2.9]}
  - {name: robot6, start: [1.4858, 1.4858], goal: [4.3142, 4.3142]}
  - {name: robot7, start: [2.9, 0.9], goal: [2.9, 4.9]}
  - {name: robot8, start: [4.3142, 1.4858], goal: [1.4858, 4.3142]}
