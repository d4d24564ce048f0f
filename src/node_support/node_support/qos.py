"""QoS per stream kind (DESIGN.md): 1 ms streams, latched signals, set-points."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOCKSTEP_WRITER_DEPTH = 1000   # samples: 1 s of a 1 kHz stream


def stream_qos(lockstep: bool, writer: bool = False) -> QoSProfile:
    """QoS of the 1 ms streams (``writer``: a publisher's).

    Depth 1 in a reader: a controller that fell behind takes the newest sample, never a
    queue of stale ones (a reader that judges every sample, the realtime supervisor,
    asks for more). Realtime: best-effort (a late sample is worthless). Lockstep:
    reliable, because a lost sample would stall simulated time until the plant's
    timeout. The control chain has one sample in flight, but a reader outside it (the
    recorder, in its own process) can be many samples behind (before the controller
    answers, the bridge and plant run free), and a writer with a history of depth 1
    would drop for it every sample it has not yet acknowledged: a lockstep writer keeps
    ``LOCKSTEP_WRITER_DEPTH``. Lockstep streams are transient-local too: how long
    discovery takes depends on the machine's load, and a reader that matched a writer
    after its first samples still gets them (a run's first samples are then the same
    whatever the load).
    """
    if lockstep:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                          depth=LOCKSTEP_WRITER_DEPTH if writer else 1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def latched_qos(depth: int = 1) -> QoSProfile:
    """QoS of set-points and the enable signal: reliable, transient-local, ``depth`` 1
    (a reader that must see every message of a burst asks for more)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def setpoint_qos(lockstep: bool) -> QoSProfile:
    """QoS of the 4 ms set-point streams: reliable; transient-local so a late joiner
    starts from the last set-point."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10 if lockstep else 1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
