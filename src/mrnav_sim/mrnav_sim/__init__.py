"""mrnav_sim: differential-drive robot model, kinematic fleet simulator, scenario schema and bringup."""
