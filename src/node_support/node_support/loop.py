"""How a node process runs: the entry point of every node, and the absolute-deadline loop
of a 1 kHz node run by itself."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

from ubhand_description.core.validation import ConfigError

from .core.timing import LoopTiming

@dataclass
class DeadlineTask:
    """A node's 1 kHz work on absolute deadlines: ``run(served)`` is called once per
    ``period`` [s] for the deadline ``served`` (``time.perf_counter``'s clock). ``timer``
    is the node's rclpy timer that does the same work when another executor spins the
    node (in-process graphs and tests); :func:`run_deadline_loop` cancels it and keeps
    in ``wake`` how late each ``run`` started after its deadline. ``serve_between``: the
    node's callbacks are answered as they come between deadlines (a node whose deadline
    work asks for an answer it must act on at once: the bridge's read, then the
    command's DAC write), instead of all at once just before the next deadline.
    ``priority``: the loop's thread under SCHED_FIFO at it, and the process's other
    threads (the middleware's) just below (:func:`realtime_priority`); while such a loop
    runs, no CPU idles in a state slower to leave than ``WAKEUP_LATENCY_LIMIT``
    (:func:`hold_wakeup_latency`)."""

    period: float
    run: Callable[[float], None]
    timer: Any = None
    wake: LoopTiming | None = None
    serve_between: bool = False
    priority: int | None = None

    def __post_init__(self):
        if self.wake is None:
            self.wake = LoopTiming(self.period)


DEADLINE_LEAD = 50e-6   # [s]: woken this early, the last stretch is spun, not slept
FINISH_GRACE = 1.0      # [s] of wall time a finished node still serves its readers
# [s] of wall time the nodes' teardown may take (their last moves -- the bridge's outputs
# zeroed, the recorder's file closed -- come first and take well under a second), below
# the 20 s after which scripts/dlr_graph.sh kills a node that did not stop.
TEARDOWN_LIMIT = 15.0


def next_deadline(deadline: float, now: float, period: float) -> float:
    """The deadline to serve after ``deadline``, at ``now``: the grid's next one, also
    when it has already passed by up to a period (a period whose work ran long makes the
    next one late, and it runs at once: a late sample, not a lost one, as ros2_control's
    controller manager does); further behind, ``now`` itself, a new grid (a loop never
    runs a burst of catch-up periods, each of them late too)."""
    following = deadline + period
    return following if now - following <= period else now


def _set_timer_slack(nanoseconds: int) -> None:
    """The kernel lets a sleeping thread wake up to its timer slack late (50 us by
    default); a 1 kHz loop asks for less. Linux only; elsewhere a no-op."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(29, nanoseconds, 0, 0, 0)          # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


HELPER_PRIORITY_BELOW = 5     # the process's other threads: this far below its loop


def realtime_priority(priority: int, helpers: bool = False) -> str:
    """Put the calling thread under SCHED_FIFO at ``priority``, as ros2_control's
    controller manager does its update loop: a 1 kHz loop that other processes can
    preempt misses its periods whenever the machine is busy. With ``helpers``, every
    other thread the process has by then (the middleware's receive and event threads)
    goes under SCHED_FIFO ``HELPER_PRIORITY_BELOW`` lower: they hold locks the loop
    takes when it serves its callbacks, and one preempted by the normal scheduler while
    it held one kept the loop waiting for it (measured on the realtime hand graph, a
    ``perf`` trace of the chain's loop thread: blocked in ``__lll_lock_wait`` 3.3-3.5 ms
    until the chain's own ``dds.shm`` thread woke it). Returns '' when done, else why
    not (the loop then runs at normal priority)."""
    import os
    import threading

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        if helpers:
            own = threading.get_native_id()
            below = os.sched_param(max(1, priority - HELPER_PRIORITY_BELOW))
            for entry in os.listdir("/proc/self/task"):
                if int(entry) != own:
                    try:
                        os.sched_setscheduler(int(entry), os.SCHED_FIFO, below)
                    except ProcessLookupError:
                        pass                    # a thread that ended meanwhile
    except (PermissionError, OSError, AttributeError) as error:
        return (f"SCHED_FIFO {priority} not permitted ({error}); the loop runs at normal "
                f"priority. Fix: grant CAP_SYS_NICE or an rtprio limit (ulimit -r).")
    return ""


# [us]: the idle states a realtime loop allows the CPUs while it runs. 0 keeps an idle CPU
# polling. On this machine (a KVM guest, the haltpoll idle driver) an idle CPU halts and
# a sleeping loop's timer then waits for the host to resume it: a 1 kHz loop sleeping to
# absolute deadlines under SCHED_FIFO 50 woke more than 1 ms late in 0.45 % of its
# periods, with the limit at 0 in 0.02 % (bench/wakeup_latency.py); on a busy host the hand
# graph carried 953-988 samples a second against 571-904 without (docs/benchmarks.md).
# The price: CPUs that never halt are preempted by the host instead, here 3 ms every 4 s.
WAKEUP_LATENCY_LIMIT = 0
CPU_LATENCY_DEVICE = "/dev/cpu_dma_latency"


def hold_wakeup_latency(limit_us: int = WAKEUP_LATENCY_LIMIT,
                        device: str = CPU_LATENCY_DEVICE) -> tuple[int | None, str]:
    """Ask the kernel's PM QoS to keep every CPU out of idle states whose exit latency
    exceeds ``limit_us`` [us], for as long as the returned file descriptor stays open
    (the request ends with it, also when the process dies), as cyclictest does for its
    measurement. Returns ``(fd, '')``, or ``(None, why not)`` when ``device`` cannot be
    written (the CPUs then idle as the system chooses)."""
    import os
    import struct

    try:
        fd = os.open(device, os.O_WRONLY)
    except OSError as error:
        return None, (f"{device}: cannot be opened ({error.strerror}); idle CPUs may halt "
                      f"and wake the loop late. Fix: run as root or grant write access to "
                      f"{device}.")
    try:
        os.write(fd, struct.pack("=i", limit_us))
    except OSError as error:
        os.close(fd)
        return None, f"{device}: the request {limit_us} us was refused ({error.strerror})."
    return fd, ""


def run_deadline_loop(executor, task: DeadlineTask, keep_going: Callable[[], bool],
                      lead: float = DEADLINE_LEAD) -> None:
    """Run ``task`` on absolute deadlines (:func:`next_deadline`) while ``keep_going()``:
    ``task.run`` serves the deadline, one callback that came meanwhile is served (the
    executor polled, not waited on: its own wake-up is far coarser than a sleep's here),
    then the loop sleeps to ``lead`` before the next deadline and waits out the lead on
    the clock. The node's callbacks are thus served at up to one a period, in the slack
    after the period's work, where a long one (a status report) delays no sample that
    is due (its inputs from outside the loop come at a few hundred a second:
    set-points, the supervisor's enable and heartbeat, its own status timers). With
    ``task.serve_between`` the executor is waited on instead of the sleep, so callbacks
    are served as they come. Timer slack is set to 1 ns. A loop with a ``priority`` holds
    :func:`hold_wakeup_latency` until it returns."""
    import os
    import sys

    if task.timer is not None:
        task.timer.cancel()
    _set_timer_slack(1)
    latency_request = None
    if task.priority is not None:
        refused = realtime_priority(task.priority, helpers=True)
        latency_request, latency_refused = hold_wakeup_latency()
        for warning in (refused, latency_refused):
            if warning:
                print(f"warning: {warning}", file=sys.stderr)
    try:
        deadline = time.perf_counter() + task.period
        while keep_going():
            remaining = deadline - time.perf_counter()
            if task.serve_between:
                while remaining > lead:
                    executor.spin_once(timeout_sec=remaining - lead)
                    remaining = deadline - time.perf_counter()
            elif remaining > lead:
                time.sleep(remaining - lead)
            while time.perf_counter() < deadline:
                pass
            task.wake.cycle(time.perf_counter(), deadline)
            task.run(deadline)
            # One callback a period: a poll costs ~30 us here, polling the whole slack
            # would cost the loop a tenth of a core.
            executor.spin_once(timeout_sec=0.0)
            deadline = next_deadline(deadline, time.perf_counter(), task.period)
    finally:
        if latency_request is not None:
            os.close(latency_request)


def check_params_files(argv) -> None:
    """Every ``--params-file`` of the command line exists and is YAML of mappings: rcl
    would otherwise refuse it inside ``rclpy.init`` with a traceback.

    Raises
    ------
    ConfigError
        Naming the file and the fix.
    """
    import yaml

    argv = list(argv)
    for flag, path in zip(argv, argv[1:]):
        if flag != "--params-file":
            continue
        try:
            with open(path, encoding="utf-8") as stream:
                data = yaml.safe_load(stream)
        except OSError as error:
            raise ConfigError(f"--params-file {path}: cannot be read ({error.strerror}). "
                              f"Fix: give the graph's ros__parameters YAML, e.g. "
                              f"config/dlr_joint.yaml.") from None
        except yaml.YAMLError as error:
            where = getattr(error, "problem_mark", None)
            line = f" at line {where.line + 1}" if where is not None else ""
            raise ConfigError(f"--params-file {path}: not valid YAML{line}. Fix: correct the "
                              f"file (node: ros__parameters: key: value).") from None
        if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
            raise ConfigError(f"--params-file {path}: expected node sections, each with "
                              f"'ros__parameters:'. Fix: write 'node_name: ros__parameters: "
                              f"key: value'.")


def run_node(node_class, args=None) -> None:
    """Entry point of every node: start, spin until Ctrl-C or SIGTERM, stop cleanly
    (:func:`run_nodes` with the one node ``node_class()``)."""
    run_nodes(lambda: [node_class()], args)


def run_nodes(build: Callable[[], list], args=None) -> None:
    """Run the nodes ``build()`` returns in one process, one thread, until Ctrl-C or
    SIGTERM, or until one says it has ``finished``; stop cleanly.

    ``build`` is called after ``rclpy.init(args)``: its nodes take the command line's
    ``--ros-args``. When one of them has a ``deadline_task``, it runs on absolute
    deadlines (:func:`run_deadline_loop`) and the others' callbacks are served between.
    A :class:`ConfigError` at start-up is printed as one line naming the parameter and
    the fix, and the process exits with status 2 instead of a traceback. rclpy's own
    signal handler is off: it would shut the context down before the nodes could make
    their last moves (the bridge zeroes its outputs, the recorder closes its file).
    Instead SIGINT and SIGTERM set a flag that the spin loop checks between bounded
    waits, so no exception is thrown into the middle of a callback or of the executor,
    and the nodes are destroyed while the context still works. The teardown is bounded
    by :data:`TEARDOWN_LIMIT`: a process asked to stop ends.
    """
    import faulthandler
    import gc
    import signal
    import sys

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = []
    # A node that will not stop can be asked where it is: SIGUSR1 prints every thread's
    # Python stack to stderr (scripts/dlr_graph.sh does so before it kills one).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # SIGINT too: a shell script's background jobs start with SIGINT ignored.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    try:
        check_params_files(sys.argv if args is None else args)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes, executor = [], None
    try:
        nodes = build()
        # rclpy's C++ events executor: the Python SingleThreadedExecutor rebuilds its wait
        # set on every wake, which kept the realtime DLR graph (separate processes, 2
        # cores) at 376 of its 1000 samples a second; with this one, 848 (README).
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        # What start-up built (rclpy, numpy, scipy, the nodes: some 165 k objects) lives as
        # long as the process; frozen, the collector's full passes skip it. Unfrozen, one
        # pass took 100 ms in the chain's process, stalling its 1 kHz loop and the
        # supervisor's heartbeat past the bridge's timeout (docs/benchmarks.md).
        gc.collect()
        gc.freeze()
        tasks = [n.deadline_task for n in nodes if getattr(n, "deadline_task", None)]
        if tasks:
            # A 1 kHz task in its own process: its work on absolute deadlines, the
            # callbacks served in between, not a timer of the executor.
            run_deadline_loop(executor, tasks[0], lambda: rclpy.ok() and not stop)
        # Bounded waits: the flag is seen within 0.1 s even when nothing arrives (a
        # node on simulated time whose /clock has stopped would otherwise wait forever).
        # A node that says it has finished ends FINISH_GRACE later, so that readers still
        # behind take its last messages from its writers.
        finished_at = None
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
            if any(getattr(node, "finished", False) for node in nodes):
                finished_at = finished_at or time.monotonic()
                if time.monotonic() - finished_at > FINISH_GRACE:
                    break
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    finally:
        # Bounded: rclpy's last call of a node's teardown (destroy_when_not_in_use, the DDS
        # node's end) has hung in a process stopped with the rest of its graph, the nodes'
        # last moves already made. Past the limit faulthandler prints every thread's stack
        # ("Timeout (0:00:15)!") and ends the process with status 1.
        faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=True)
        try:
            # Take the nodes out of the executor before destroying them: destroying a
            # node an executor still holds can spin forever in rclpy's destroy_node (its
            # guard condition stays in use), which hung stops here.
            if executor is not None:
                for node in nodes:
                    executor.remove_node(node)
                executor.shutdown(timeout_sec=1.0)
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()
