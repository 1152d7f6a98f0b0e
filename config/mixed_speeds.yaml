# Robots of three speeds: a slow one (0.08 m/s) and a fast one (0.5 m/s) both go east through one 0.6 m
# corridor, the slow one ahead; a third (0.3 m/s) comes the other way and waits at the corridor's far end.
# The fast robot follows the slow one through the corridor at about its speed (the steady speeds of
# planner parameter steady_window), not catching it up and braking in turn. Plan: python -m mrnav_planner.plan
# --scenario config/mixed_speeds.yaml --out paths.json --fleet-plot fleet.png; drive: bringup --scenario ...
name: mixed-speeds
workspace: {xmin: 0.0, ymin: 0.0, xmax: 10.0, ymax: 4.0}
obstacles:
  - {type: rectangle, min: [2.0, 0.0], max: [8.0, 1.7]}
  - {type: rectangle, min: [2.0, 2.3], max: [8.0, 4.0]}
robots:
  - {name: slow, start: [1.5, 2.0], goal: [9.5, 2.0], nominal_speed: 0.08}
  - {name: fast, start: [0.5, 2.0], goal: [9.0, 3.5], nominal_speed: 0.5}
  - {name: mid, start: [9.5, 0.5], goal: [0.5, 0.5], nominal_speed: 0.3}
