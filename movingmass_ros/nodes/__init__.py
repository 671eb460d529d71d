"""The ROS 2 nodes: one Node class and one main() per module, one console script per node."""
