# Three robots on long paths across a 50 m x 50 m open field: 4264 lockstep steps at T = 0.1 s, past the
# 2000-sample depth of the step lanes to the launcher (bench/long_mission.py; docs/benchmarks/graph.md,
# "Missions beyond 2000 steps").
#   python -m mrnav_sim.bringup --scenario config/long_open_field.yaml
name: long-open-field
workspace: {xmin: 0.0, ymin: 0.0, xmax: 50.0, ymax: 50.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: circle, center: [25.0, 25.0], radius: 2.0}
  - {type: rectangle, min: [12.0, 30.0], max: [14.0, 36.0]}
  - {type: circle, center: [36.0, 14.0], radius: 1.5}
robots:
  - {name: robot1, start: [2.0, 2.0], goal: [47.0, 47.0]}
  - {name: robot2, start: [2.0, 48.0], goal: [48.0, 4.0]}
  - {name: robot3, start: [4.0, 25.0], goal: [46.0, 27.0]}
