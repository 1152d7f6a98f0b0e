# Four robots in a two-room lab given as an occupancy-grid map (config/maps/lab.yaml + lab.pgm): the workspace is
# the map's extent, its occupied and unknown cells are obstacles. Two robots swap corners through the door; two
# cross the rooms the other way.
name: lab-map
map: maps/lab.yaml
robots:
  - {name: robot1, start: [0.5, 0.5], goal: [5.5, 3.5]}
  - {name: robot2, start: [5.5, 3.5], goal: [0.5, 0.5]}
  - {name: robot3, start: [1.0, 2.0], goal: [5.0, 2.0]}
  - {name: robot4, start: [5.0, 2.0], goal: [1.5, 1.5]}
