"""The rotary inverted pendulum through the same graph as the other devices (plant behind
the virtual board, bridge, balance controller in the joint control task), lockstep.

Bounds: from 0.1 rad at rest, inside the region the LQR catches through the board's
quantization (|theta(0)| <= 0.2 rad, test_pendulum.py), the pendulum is upright within
0.02 rad after 1.5 s; while the arm moves 0.5 rad in 1.5 s it stays within 0.1 rad of the
top, and the arm ends within 0.05 rad of its reference."""
import numpy as np

from conftest import ROOT

CONFIG = ROOT / "config" / "pendulum.yaml"


def run(graph, until: float):
    """Step the graph to ``until`` [s]: the times and true states every 10 ms."""
    board = graph.board
    times, states = [], []
    while board.time < until - 1e-9:
        graph.run_until(board.time + 0.01, wall_timeout=60.0)
        times.append(board.time)
        states.append(board.x.copy())
    return np.array(times), np.array(states)


def test_the_graph_catches_and_balances_the_pendulum(make_graph):
    graph = make_graph((ROOT / "config" / "pendulum_trajectory.yaml").read_text(),
                       config=CONFIG)
    times, states = run(graph, 5.5)
    assert graph.nodes["supervisor"].watchdog.enabled
    caught = (times > 1.5) & (times < 1.6)
    assert np.max(np.abs(states[caught, 1])) < 0.02
    moving = (times > 1.5) & (times < 4.5)
    assert np.max(np.abs(states[moving, 1])) < 0.1
    assert np.max(np.abs(states[moving, 0])) > 0.3           # the arm did swing out
    assert abs(states[-1, 0]) < 0.05 and abs(states[-1, 1]) < 0.02


def test_the_graph_swings_the_pendulum_up_and_balances_it(make_graph):
    """config/pendulum_swing_up.yaml: hanging at rest at t = 0, caught within 10 s (the
    core's test: about 4.7 s), then upright within 0.02 rad while the arm returns to its
    reference, within 0.1 rad while it swings 0.5 rad out and back (9-14.5 s), and the arm
    within 0.05 rad of its reference at the end. The supervisor, with its arm range, never
    trips."""
    config = ROOT / "config" / "pendulum_swing_up.yaml"
    graph = make_graph((ROOT / "config" / "pendulum_swing_up_trajectory.yaml").read_text(),
                       config=config)
    times, states = run(graph, 17.0)
    upright = (states[:, 1] + np.pi) % (2 * np.pi) - np.pi
    assert graph.nodes["supervisor"].watchdog.enabled
    assert graph.nodes["joint_control"].status.counters["catches"] == 1
    caught = times[np.flatnonzero(np.abs(upright) < 0.25)[0]]
    assert caught < 10.0
    assert np.max(np.abs(upright[times < caught - 1.0])) > 2.5      # it hung down first
    settled = (times > caught + 1.0) & (times < 9.0)
    assert np.max(np.abs(upright[settled])) < 0.02
    moving = (times > 9.0) & (times < 14.5)
    assert np.max(np.abs(upright[moving])) < 0.1
    assert np.max(states[moving, 0]) > 0.4                       # the arm did swing out
    assert abs(states[-1, 0]) < 0.05 and abs(upright[-1]) < 0.02
