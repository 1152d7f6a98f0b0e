"""Several robots in space and time: prioritised planning, velocity tuning along paths, start delays (pure, no ROS)."""
