# A T-junction of corridors 0.6 m wide (one robot wide): a and b swap the ends of the east-west corridor, c comes
# down from the end of the 3.2 m stem to d's start, d goes up to c's. The stem is the only place to wait in, and it
# must be emptied before it is used: no priority order places the four in one phase, nor do two phases (step aside,
# then drive; or one or two robots waiting in a bay first). The planner finds an order of moves on a roadmap of the
# free space, one robot driving at a time (d up into the stem, a into its mouth, b through, a on, d back down, c
# down and west, d up), plans each move, joins them and shortens every wait the others' motions allow.
name: tee-junction
workspace: {xmin: 0.0, ymin: 0.0, xmax: 8.0, ymax: 5.0}
sample_time: 0.1
robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
clearance: 0.05
nominal_speed: 0.15
obstacles:
  - {type: rectangle, min: [0.0, 0.0], max: [8.0, 1.2]}     # south wall of the corridor (y 1.2 .. 1.8)
  - {type: rectangle, min: [0.0, 1.8], max: [3.7, 5.0]}     # west of the stem (x 3.7 .. 4.3)
  - {type: rectangle, min: [4.3, 1.8], max: [8.0, 5.0]}     # east of the stem
robots:
  - {name: a, start: [0.5, 1.5], goal: [7.5, 1.5]}
  - {name: b, start: [7.5, 1.5], goal: [0.5, 1.5]}
  - {name: c, start: [4.0, 4.5], goal: [1.0, 1.5]}
  - {name: d, start: [1.0, 1.5], goal: [4.0, 4.5]}
