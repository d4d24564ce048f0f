"""The devices' kinematics and dynamics as ``f(t, x, u, p)`` with frozen dataclass
parameters, and their integrators: the one model that the controllers, the plant, the
tests, the benchmarks and the diagnosis share (numpy and numba, no ROS)."""
