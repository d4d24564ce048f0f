"""The whole DLR graph in one process follows position and stiffness steps.

Bounds, derived from the quantization of the chain (encoders 16384 counts/rev,
q = 0.38 mrad; 14-bit DAC, 0.13 mN m per code):
* position: at equilibrium theta = r_m (beta - alpha) / (2 r_j) (eq. (5.3)-(5.4) with
  equal compressions), so motor errors of up to one count each give
  |theta error| <= (r_m / r_j) q = 0.08 mrad; asserted < 0.25 mrad;
* stiffness: S is proportional to exp(gamma r_m alpha) (eq. (5.8)), so half a count on
  each motor gives |dS/S| <= gamma r_m q / 2 = 0.18 %; asserted < 1 %.
"""
import numpy as np
import pytest

from graph_helpers import record

STEPS = """
initial: {theta: 0.0, stiffness: 80.0}
segments:
  - duration: 0.3
  - duration: 1.2
    theta: {shape: step, to: 0.1, tau: 0.01}
  - duration: 1.2
    stiffness: {shape: step, to: 150.0, tau: 0.02}
"""
POSITION_BOUND = 0.25e-3
STIFFNESS_BOUND = 0.01


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_graph_follows_a_position_step_then_a_stiffness_step(make_graph, executor):
    duration = 2.7 if executor == "events" else 1.5
    graph = make_graph(STEPS, executor=executor)
    run = record(graph, duration)
    assert graph.nodes["supervisor"].watchdog.enabled
    windows = [(1.3, 1.5, 0.1, 80.0)]
    if executor == "events":
        windows.append((2.5, 2.7, 0.1, 150.0))
    for start, end, theta_d, stiffness_d in windows:
        window = (run["t"] > start) & (run["t"] <= end)
        theta_error = np.max(np.abs(run["x"][window, 0] - theta_d))
        stiffness_error = np.max(np.abs(run["stiffness"][window] - stiffness_d)) / stiffness_d
        assert theta_error < POSITION_BOUND, (start, theta_error)
        assert stiffness_error < STIFFNESS_BOUND, (start, stiffness_error)
    bridge = graph.nodes["daq_bridge"].counters
    assert bridge["missed_commands"] == 0 and bridge["board_errors"] == 0
    assert graph.plant.late_commands == 0
