"""Sampling helpers for whole-graph tests, running a graph's script to its end, and the
in-process executor of the loop tests (chain, tasks)."""
import os
import signal
import subprocess

import numpy as np

from ubhand_description.models.dlr_joint import stiffness
from ubhand_description.core.dlr_joint import load_dlr_joint

PARAMS = load_dlr_joint().params
PERIOD = 1e-3


def record(graph, until: float) -> dict:
    """Step the graph to ``until`` [s], one sample at a time, and return per-step arrays:
    time, true state and the torques the plant applied over the step just taken."""
    board = graph.board
    times, states, applied = [], [], []
    while board.time < until - 1e-9:
        graph.run_until(board.time + PERIOD, wall_timeout=60.0)
        times.append(board.time)
        states.append(board.x.copy())
        applied.append(board.applied.copy())
    states = np.array(states)
    return {"t": np.array(times), "x": states, "applied": np.array(applied),
            "stiffness": np.array([stiffness(x[0], x[2], x[4], PARAMS) for x in states])}


def run_to_end(command, timeout: float, **kwargs) -> subprocess.CompletedProcess:
    """Run ``command`` (text output captured) in a session of its own until it ends or
    ``timeout`` [s] passes; whatever happens, its process group (a script and every
    node it started) is killed before this returns or raises."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True, **kwargs)
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


class InProcessNodes:
    """Nodes built in the test's own process, served by one events executor; :meth:`stop`
    takes them out of it and destroys them (call it in a ``finally`` or a fixture's
    teardown)."""

    def __init__(self, context):
        from rclpy.experimental import EventsExecutor

        self.executor = EventsExecutor(context=context)
        self.nodes = []

    def add(self, *nodes) -> None:
        for node in nodes:
            self.nodes.append(node)
            self.executor.add_node(node)

    def stop(self) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
        self.executor.shutdown(timeout_sec=1.0)
        for node in reversed(self.nodes):
            node.destroy_node()


def spin_until(executor, predicate, rounds: int = 2000) -> bool:
    """Serve ``executor``'s callbacks (10 ms bounded waits, ``rounds`` of them at most)
    until ``predicate()`` holds; whether it does."""
    for _ in range(rounds):
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()
