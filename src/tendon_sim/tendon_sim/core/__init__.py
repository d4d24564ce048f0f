"""Plant models, integrators and the virtual board (numpy only, no ROS)."""
