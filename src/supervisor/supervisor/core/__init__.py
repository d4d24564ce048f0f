"""Watchdog rules, limits and MCAP schema text (no ROS)."""
