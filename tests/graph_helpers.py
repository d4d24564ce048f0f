"""Sampling helpers for whole-graph tests."""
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
