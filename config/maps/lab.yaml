# A map as nav2's map_saver_cli writes it (see mrnav_sim.model.occupancy_map): 6 m x 4 m, 5 cm cells.
image: lab.pgm
mode: trinary
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196   # below 50/255: the grey 205 that map_saver writes for unknown cells stays unknown
