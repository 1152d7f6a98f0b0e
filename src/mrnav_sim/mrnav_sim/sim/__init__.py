"""The kinematic fleet simulator: its pure core, disturbances, and ``sim_node``."""
