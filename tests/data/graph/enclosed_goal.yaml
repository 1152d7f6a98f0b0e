# One robot whose goal lies inside a closed ring of four walls: the planner finds no path, so the launcher
# must end the mission with exit 1 and name the robot (tests/test_graph_exits.py).
name: enclosed-goal
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 5.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
obstacles:
  - {type: rectangle, min: [2.5, 2.5], max: [4.5, 2.7]}
  - {type: rectangle, min: [2.5, 4.3], max: [4.5, 4.5]}
  - {type: rectangle, min: [2.5, 2.5], max: [2.7, 4.5]}
  - {type: rectangle, min: [4.3, 2.5], max: [4.5, 4.5]}
robots:
  - {name: robot1, start: [1.0, 1.0], goal: [3.5, 3.5]}
