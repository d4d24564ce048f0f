"""Keep every ROS process this project starts on this machine, in a domain of its own
unless the user named one.

Default DDS discovery multicasts onto the machine's network; ``LOCALHOST`` keeps it on
loopback, and is what every process of the project uses unless a graph spread over
several machines is asked for explicitly (``scripts/dlr_graph.sh --discovery subnet``;
never read from the environment). A test session takes a domain id of its own, whatever
the shell says, so that concurrent sessions do not see each other; a demo or a script
keeps a ``ROS_DOMAIN_ID`` the user set (so that a second terminal can attach
``ros2 topic echo`` or rviz) and takes one of its own otherwise. Call :func:`isolate`
before ``rclpy.init``.
"""
from __future__ import annotations

import os

# Domain ids this project hands out: demos and scripts 1-100, test sessions 101-200
# (FastDDS maps ids up to 232 to valid UDP ports).
DEMO_DOMAINS = range(1, 101)
TEST_DOMAINS = range(101, 201)
DISCOVERY_RANGES = ("localhost", "subnet")


def isolate(domains: range = DEMO_DOMAINS, seed: int | None = None,
            keep_user_domain: bool = False, discovery: str = "localhost") -> int:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE (``discovery``, LOCALHOST by default) and a
    ROS_DOMAIN_ID: the user's with ``keep_user_domain`` when one is set, else one from
    ``domains`` derived from ``seed`` (default: the process id). Returns the id.

    Raises
    ------
    ValueError
        For a ``discovery`` that is not one of :data:`DISCOVERY_RANGES`.
    """
    if discovery not in DISCOVERY_RANGES:
        raise ValueError(f"discovery {discovery!r}: expected one of {DISCOVERY_RANGES}")
    user = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if keep_user_domain and user.isdigit():
        domain = int(user)
    else:
        seed = os.getpid() if seed is None else seed
        domain = domains[seed % len(domains)]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery.upper()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.pop("ROS_LOCALHOST_ONLY", None)       # deprecated; conflicts with the above
    os.environ.pop("ROS_STATIC_PEERS", None)
    return domain
