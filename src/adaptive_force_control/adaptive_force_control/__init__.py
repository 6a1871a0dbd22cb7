"""Yao & Tomizuka adaptive motion and force control: the ROS-free core."""
