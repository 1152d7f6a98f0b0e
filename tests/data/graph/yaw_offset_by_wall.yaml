# One robot started 0.35 rad off its straight reference, 0.5 m from a wall it is turned towards.
# A feedback controller (the MERNN) turns back onto the reference; open-loop feedforward drives into the
# wall (tests/test_graph_exits.py: a run that must end in a contact). The tests plan it with the planner's
# start_along_heading false: by default the reference would leave along the robot's heading, no offset at all.
name: yaw-offset-by-wall
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 2.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles: []
robots:
  - {name: robot1, start: [1.0, 0.5, -0.35], goal: [4.0, 0.5]}
