"""Numerics of movingmass_ros: numpy and scipy only, no rclpy, no files, no clock, no processes; of the
package only its config types (``params``) and errors. test/core/test_imports.py holds every module to it."""
