"""The tracking controllers behind one interface (MERNN, Kanayama, feedforward) and the controller node's logic without ROS."""
