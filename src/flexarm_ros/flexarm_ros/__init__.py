"""flexarm_ros: the ROS 2 layer shared by the flexarm nodes (topics, QoS, messages, CDR, node base)."""
