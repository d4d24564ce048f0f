"""Device descriptions as validated data; no ROS."""
