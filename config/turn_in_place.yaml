# Turns in place: robot1 starts facing away from its path (yaw pi) and must end facing north;
# robot2 starts at right angles to its path and ends facing west. Each turns on the spot first,
# drives its path, and turns on the spot to its goal yaw last (see mrnav_planner.path.turns).
name: turn-in-place
workspace: {xmin: 0.0, ymin: 0.0, xmax: 4.0, ymax: 3.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: circle, center: [2.0, 1.2], radius: 0.3}
robots:
  - {name: robot1, start: [0.6, 1.0, 3.14159265], goal: [3.4, 1.0, 1.5707963]}
  - {name: robot2, start: [0.6, 2.4, -1.5707963], goal: [3.4, 2.4, 3.14159265]}
