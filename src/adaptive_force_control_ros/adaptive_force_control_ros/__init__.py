"""ROS 2 nodes of the adaptive motion and force controller, and ROS-free bag analysis."""
