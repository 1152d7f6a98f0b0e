"""ROS 2 plumbing shared by every node: topic names and QoS, message conversions, parameters, spin loop, domain ids, the node container."""
