"""Pure control code (numpy/scipy only, no ROS, no clock)."""
