# A map as nav2's map_saver_cli writes it (see mrnav_sim.model.occupancy_map): 6 m x 4 m, 5 cm cells.
image: lab.pgm
mode: trinary
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.25    # as Nav2's map_saver_cli writes it (map_saver's unknown grey 205 stays unknown here all the same)
