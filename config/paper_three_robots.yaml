# The paper's three-robot mission (Kanoon et al., Section 4): starts and goals
# converted from cm to m, in a 7 m x 7 m workspace. The paper's Fig. 6 obstacle
# layout is not given numerically; these obstacles are our own, placed so that
# every robot's straight line from start to goal is blocked.
name: paper-three-robots
workspace: {xmin: 0.0, ymin: 0.0, xmax: 7.0, ymax: 7.0}      # [m]
sample_time: 0.1                                             # T [s]
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05       # [m]
nominal_speed: 0.15   # [m/s]
obstacles:
  - {type: circle, center: [3.2, 2.85], radius: 0.55}                      # blocks robot1
  - {type: rectangle, min: [2.0, 3.9], max: [2.5, 4.9]}                    # blocks robot2
  - {type: polygon, vertices: [[3.55, 5.05], [4.35, 5.35], [3.75, 6.05]]}  # blocks robot3
  - {type: polygon, vertices: [[4.0, 1.0], [4.6, 1.2], [4.3, 1.9]]}
  - {type: rectangle, min: [4.7, 2.2], max: [5.3, 3.4]}
  - {type: circle, center: [1.2, 1.5], radius: 0.6}
  - {type: circle, center: [5.2, 4.1], radius: 0.3}
robots:
  - {name: robot1, start: [0.5, 4.6], goal: [5.9, 1.1]}
  - {name: robot2, start: [0.9, 3.75], goal: [3.72, 4.73]}
  - {name: robot3, start: [2.1, 6.1], goal: [5.6, 4.9]}
