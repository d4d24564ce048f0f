"""Loop timing statistics (no ROS)."""
