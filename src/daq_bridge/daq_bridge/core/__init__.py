"""Board descriptions, channel maps, code <-> physical conversion, backends; no ROS."""
