"""One robot's path (QOPSO): quarter-orbit decomposition and search, PSO, tightening, smoothing, exact clearance and timing of the reference (pure, no ROS)."""
