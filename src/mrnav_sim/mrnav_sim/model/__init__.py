"""The shared robot model: kinematics (Eqs. 1-3), exact geometry, the scenario schema, parameter schemas (pure, no ROS)."""
