"""Recording: every run as a rosbag2 (MCAP), and the report re-made from a bag."""
