"""Numerics of movingmass_ros: numpy and scipy only, no rclpy, no files, no clock."""
