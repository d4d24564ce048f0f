"""Watchdog rules, timing statistics and MCAP schema text (no ROS)."""
