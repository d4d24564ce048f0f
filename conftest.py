"""Test-session isolation: every ROS participant of the suite stays on localhost and in
a domain of its own, whatever the user's shell says. Runs before any test imports rclpy.

Under pytest-xdist (``make test`` runs two workers) each worker is a session of its own:
its domain follows from the controller's process id and the worker's index, so the two
workers never share one (two sessions of different controllers may, one time in 100)."""
import os

from node_support.isolation import TEST_DOMAINS, isolate

_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
SESSION_DOMAIN = isolate(TEST_DOMAINS, seed=(os.getppid() + int(_WORKER[2:])
                                             if _WORKER.startswith("gw") else None))
