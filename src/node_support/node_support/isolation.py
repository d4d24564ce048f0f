"""Keep every ROS process this project starts on this machine and in its own domain.

Default DDS discovery multicasts onto the machine's network; ``LOCALHOST`` keeps it on
loopback. Each process group (a test session, a demo run, a script) takes a domain id of
its own so that concurrent runs do not see each other. Call :func:`isolate` before
``rclpy.init``.
"""
from __future__ import annotations

import os

# Domain ids this project hands out: demos and scripts 1-100, test sessions 101-200
# (FastDDS maps ids up to 232 to valid UDP ports).
DEMO_DOMAINS = range(1, 101)
TEST_DOMAINS = range(101, 201)


def isolate(domains: range = DEMO_DOMAINS, seed: int | None = None) -> int:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID from ``domains``.

    The id is derived from ``seed`` (default: the process id). Returns the id.
    """
    seed = os.getpid() if seed is None else seed
    domain = domains[seed % len(domains)]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.pop("ROS_LOCALHOST_ONLY", None)       # deprecated; conflicts with the above
    os.environ.pop("ROS_STATIC_PEERS", None)
    return domain
