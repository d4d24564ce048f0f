"""Machine stalls: when a thread nothing can preempt was kept from running anyway.

    python3 bench/stall_watch.py --seconds 60 [--priority 95] [--threshold 0.0015] [--cpu N]

A 1 kHz loop sleeping to absolute deadlines (the last 50 us spun) under SCHED_FIFO at
``--priority``, above the chain's loop (``ubhand_bringup/chain.py``), doing nothing else:
the guest's scheduler cannot keep it from its deadline, so a wake-up late by more than
``--threshold`` is the machine itself not running (the virtual machine's host, firmware,
the kernel with interrupts off). Prints one JSON object: the priority it got (null when
SCHED_FIFO is refused: then its stalls include the scheduler's), the periods, and every
stall as [wall-clock start (time.time() seconds), duration (s)]. With ``--cpu`` the loop
stays on that CPU: the host stops each virtual CPU on its own, and a thread on the other
one sees nothing of it. No ROS: used by ``bench/soak.py`` (one watch on each CPU) to tell
a task's silence from the machine's.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import time

SPIN = 50e-6      # [s] spun before each deadline instead of slept


def watch(seconds: float, threshold: float, period: float = 1e-3) -> list[list[float]]:
    """Run the loop for ``seconds``; return the stalls as [wall start, duration] [s]."""
    wall_offset = time.time() - time.perf_counter()
    stalls = []
    deadline = time.perf_counter() + period
    end = deadline + seconds
    while deadline < end:
        remaining = deadline - time.perf_counter()
        if remaining > SPIN:
            time.sleep(remaining - SPIN)
        while time.perf_counter() < deadline:
            pass
        late = time.perf_counter() - deadline
        if late > threshold:
            stalls.append([deadline + wall_offset, late])
        # A late wake-up starts a new grid: the next deadline a period after it.
        deadline = deadline + period if late < period else time.perf_counter() + period
    return stalls


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, required=True)
    parser.add_argument("--priority", type=int, default=95)
    parser.add_argument("--threshold", type=float, default=1.5e-3,
                        help="lateness that counts as a stall [s] (default: %(default)s)")
    parser.add_argument("--cpu", type=int, default=None, help="watch this CPU only")
    args = parser.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    priority = args.priority
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError):
        priority = None
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(29, 1, 0, 0, 0)          # PR_SET_TIMERSLACK: 1 ns
    except OSError:
        pass
    stalls = watch(args.seconds, args.threshold)
    print(json.dumps({"priority": priority, "threshold_s": args.threshold,
                      "seconds": args.seconds, "cpu": args.cpu, "stalls": stalls}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
