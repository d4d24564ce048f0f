"""The rotary inverted pendulum through the same graph as the other devices (plant behind
the virtual board, bridge, balance controller in the joint control task), lockstep.

Bounds: from 0.1 rad at rest, inside the region the LQR catches through the board's
quantization (|theta(0)| <= 0.2 rad, test_pendulum.py), the pendulum is upright within
0.02 rad after 1.5 s; while the arm moves 0.5 rad in 1.5 s it stays within 0.1 rad of the
top, and the arm ends within 0.05 rad of its reference."""
import numpy as np

from conftest import ROOT

CONFIG = ROOT / "config" / "pendulum.yaml"


def test_the_graph_catches_and_balances_the_pendulum(make_graph):
    graph = make_graph((ROOT / "config" / "pendulum_trajectory.yaml").read_text(),
                       config=CONFIG)
    board = graph.board
    times, states = [], []
    while board.time < 5.5 - 1e-9:
        graph.run_until(board.time + 0.01, wall_timeout=60.0)
        times.append(board.time)
        states.append(board.x.copy())
    times, states = np.array(times), np.array(states)
    assert graph.nodes["supervisor"].watchdog.enabled
    caught = (times > 1.5) & (times < 1.6)
    assert np.max(np.abs(states[caught, 1])) < 0.02
    moving = (times > 1.5) & (times < 4.5)
    assert np.max(np.abs(states[moving, 1])) < 0.1
    assert np.max(np.abs(states[moving, 0])) > 0.3           # the arm did swing out
    assert abs(states[-1, 0]) < 0.05 and abs(states[-1, 1]) < 0.02
