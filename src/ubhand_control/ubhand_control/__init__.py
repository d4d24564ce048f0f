"""Kinematics, controllers, filters and setpoint sources of the UB Hand 3 and the DLR joint."""
