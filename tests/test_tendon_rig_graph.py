"""The whole graph drives the tendon-sheath rig (Fig. 3.13) through the virtual board:
potentiometers and load cells on the 16-bit ADC, the actuator force on a 14-bit DAC.

Bound: after a step of the set-point to 8 N the output tension's mean error over the
last 0.5 s is within 0.3 N; its RMS within 0.5 N for the optimal controller and 1 N for
the friction compensator, whose switching law keeps a limit cycle (Fig. 3.14: bounded,
fast-varying error). Those are the figures of the same controllers on the plain model
(tests/test_tension_controllers.py), plus the board's quantization (3 mN per load-cell
code) and one sample of transport.
"""
import numpy as np
import pytest

from conftest import RIG_CONFIG

STEP = """
initial: {tension: 2.0}
segments:
  - duration: 0.5
  - duration: 1.5
    tension: {shape: step, to: 8.0, tau: 0.02}
"""


@pytest.mark.parametrize("controller, model", [("optimal_tension", "three_mass"),
                                               ("friction_compensation", "three_mass"),
                                               ("optimal_tension", "lumped")])
def test_graph_controls_the_rig_output_tension(make_graph, controller, model):
    graph = make_graph(STEP, config=RIG_CONFIG,
                       overrides={"joint_control": {"controller": controller},
                                  "plant": {"tendon_model": model}})
    board = graph.plant.board
    t_out, times = [], []
    while board.time < 2.0 - 1e-9:
        graph.run_until(board.time + 1e-3)
        times.append(board.time)
        t_out.append(board.outputs()["t_out"])
    times, t_out = np.array(times), np.array(t_out)
    assert graph.nodes["supervisor"].watchdog.enabled
    tail = times > 1.5
    error = 8.0 - t_out[tail]
    assert abs(error.mean()) < 0.3, error.mean()
    assert np.sqrt(np.mean(error ** 2)) < (0.5 if controller == "optimal_tension" else 1.0)
    assert 0.0 < t_out.min() and t_out.max() < 12.0    # tendon never slack, no runaway
