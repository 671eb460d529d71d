"""Side effects: serial lasers, NI-DAQmx devices. No rclpy here either."""
