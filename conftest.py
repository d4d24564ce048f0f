"""Test-session isolation: every ROS participant of the suite stays on localhost and in
a domain of its own, whatever the user's shell says. Runs before any test imports rclpy.

The suite runs on pytest-xdist workers (``make test``): each worker is a session of its
own, and the workers of one run take consecutive domains (from the run's id), so that
two workers never share one whatever their process ids."""
import os

from node_support.isolation import TEST_DOMAINS, isolate


def _seed() -> int | None:
    run, worker = os.environ.get("PYTEST_XDIST_TESTRUNUID"), os.environ.get(
        "PYTEST_XDIST_WORKER", "")
    if not run or not worker.startswith("gw"):
        return None                                       # one process: its pid
    return int(run, 16) + int(worker[2:])


SESSION_DOMAIN = isolate(TEST_DOMAINS, seed=_seed())
