# One robot, a 0.6 m straight run in an empty room (about 4 s): small and quick enough to run in
# realtime (tests/test_graph_exits.py).
name: short-line
workspace: {xmin: 0.0, ymin: 0.0, xmax: 3.0, ymax: 2.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.3
obstacles: []
robots:
  - {name: robot1, start: [1.0, 1.0], goal: [1.6, 1.0]}
