# The transforms of one tf broadcast (tf2_msgs/msg/TFMessage of ROS 2 Jazzy, the same fields: the same type and
# type hash on the wire, so that RViz, tf2_echo and every tf2 listener read it).
geometry_msgs/TransformStamped[] transforms
