"""Identification of the DLR joint's elastic elements (5.6) on simulated pull-up runs
(Fig. 5.9): one element lifts the link against gravity while its motor follows a slow
0.2 Hz pull with an 8 Hz, 0.01 rad dither (so that the element's damping shows)."""
import json
import math

import numpy as np
import pytest
import yaml
from mcap_ros2.writer import Writer

from supervisor.core.msg_definitions import full_definition

from ubhand_description.models import dlr_joint as plant
from ubhand_control.core.identification import (ElementEstimate, OnlineIdentification,
                                                 RecursiveLeastSquares,
                                                 adaptive_window_derivative, compression,
                                                 element_load, identify_offline,
                                                 motor_side_load, smoothing_kernel)
from ubhand_control.identify import main as identify_main
from ubhand_description.core.dlr_joint import default_data_file, load_dlr_joint

P = load_dlr_joint().params.replace(g=9.81)
DT = 1e-3
ENCODER_ZERO = 0.123            # [rad]: where alpha's encoder happened to start


DAC_CODE = 1.3e-4               # [N m]: the torque command's resolution
COUNT = 2 * math.pi / 16384     # [rad]: one count of the 14-bit encoders


def _pull_up(seconds, with_torque=False):
    """True theta, alpha per sample (and alpha's commanded torque over the period that
    ends at it): the beta element backed off (slack throughout), alpha's motor on a PD
    servo (K_p 20 N m/rad, K_d 0.03 N m s/rad) at 1 kHz."""
    x = plant.rest_state(0.0, 0.0, -6.0)
    times, states, torques = [], [], []
    for k in range(int(round(seconds / DT))):
        t = k * DT
        alpha_d = 1.9 * (1 - math.cos(2 * math.pi * 0.2 * t)) + 0.01 * math.sin(
            2 * math.pi * 8 * t) + 0.05
        torque = np.clip([20.0 * (alpha_d - x[2]) - 0.03 * x[3], 0.0], -1.0, 1.0)
        torque = np.round(torque / DAC_CODE) * DAC_CODE
        x = plant.advance(x, torque, P, DT, 4)
        times.append(t + DT)
        states.append(x.copy())
        torques.append(torque[0])
    if with_torque:
        return np.array(times), np.array(states), np.array(torques)
    return np.array(times), np.array(states)


def test_the_adaptive_window_follows_a_quantized_sine():
    """14-bit encoder on a 0.5 rad, 0.5 Hz sine: the slope of the widest line that stays
    within one count is within 2 % of A w RMS, far better than a first difference
    (one count per ms is 0.38 rad/s, 24 % of A w)."""
    count = 2 * math.pi / 16384
    t = np.arange(4000) * DT
    w = math.pi
    q = np.round(0.5 * np.sin(w * t) / count) * count
    rate = adaptive_window_derivative(q, DT, count)
    error = (rate - 0.5 * w * np.cos(w * t))[60:-60]
    assert np.sqrt(np.mean(error ** 2)) < 0.02 * 0.5 * w
    line = adaptive_window_derivative(3.0 * t, DT, 1e-9)
    assert np.allclose(line, 3.0)


def test_offline_identification_recovers_the_element_within_table_5_2():
    """From theta and alpha alone (alpha's zero unknown): k and b within 10 %, gamma
    within 1 % (Table 5.2's spreads) of the plant's Table 5.3 values."""
    t, x = _pull_up(10.0)
    estimate = identify_offline(t, x[:, 0], x[:, 2] + ENCODER_ZERO, P, noise=1e-9,
                                acceleration_window=5)
    assert estimate.k == pytest.approx(P.k, rel=0.10)
    assert estimate.b == pytest.approx(P.b, rel=0.10)
    assert estimate.gamma == pytest.approx(P.gamma, rel=0.01)
    # eps_0 absorbs the encoder's zero: gamma r_m zero.
    assert estimate.eps_0 == pytest.approx(estimate.gamma * P.r_m * ENCODER_ZERO, abs=0.02)


def test_from_14_bit_encoders_the_motor_side_load_meets_table_5_2():
    """Quantized encoders (alpha's zero unknown) and the commanded torque: the force
    read at the motor, r_m F = tau - b_m alpha' - J_m alpha'', gives k and b within 10 %
    and gamma within 1 %."""
    t, x, torque = _pull_up(10.0, with_torque=True)
    theta = np.round(x[:, 0] / COUNT) * COUNT
    alpha = np.round(x[:, 2] / COUNT) * COUNT + ENCODER_ZERO
    force = motor_side_load(t, alpha, torque, P, window=41)
    estimate = identify_offline(t, theta, alpha, P, COUNT, force=force, smoothing=41)
    assert estimate.k == pytest.approx(P.k, rel=0.10)
    assert estimate.b == pytest.approx(P.b, rel=0.10)
    assert estimate.gamma == pytest.approx(P.gamma, rel=0.01)


def test_recursive_least_squares_converges_and_forgets():
    rng = np.random.default_rng(0)
    rls = RecursiveLeastSquares([0.0, 0.0], 1e3, rho=0.99)
    for _ in range(500):
        u = rng.normal(size=2)
        rls.update(u @ [2.0, -1.0] + 1e-3 * rng.normal(), u)
    assert np.allclose(rls.estimate, [2.0, -1.0], atol=1e-3)
    for _ in range(1000):                         # the plant changes: it follows
        u = rng.normal(size=2)
        rls.update(u @ [3.0, -1.0], u)
    assert np.allclose(rls.estimate, [3.0, -1.0], atol=1e-3)


def test_online_identification_holds_the_true_element():
    """Started at the true parameters after the thesis's 1 s, the two coupled
    estimators (5.118)-(5.130) stay there on a clean run: each one's error does not
    feed the other's."""
    t, x = _pull_up(6.0)
    force = element_load(t, x[:, 0], P, 1e-9, acceleration_window=5)
    eps = compression(x[:, 0], x[:, 2], P)
    rate = adaptive_window_derivative(eps, DT, 1e-12)
    online = OnlineIdentification(ElementEstimate(P.k, P.b, P.gamma, 0.0, 0.0))
    for i in range(60, len(t) - 60):
        online.update(t[i], force[i], eps[i], rate[i])
    final = online.estimate
    assert final.k == pytest.approx(P.k, rel=0.02)
    assert final.b == pytest.approx(P.b, rel=0.02)
    assert final.gamma == pytest.approx(P.gamma, rel=0.01)



def _description(tmp_path, g):
    data = yaml.safe_load(default_data_file().read_text())
    data["mechanics"]["g"] = g
    path = tmp_path / "dlr.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _recording(tmp_path, seconds=10.0, quantize=False):
    """motor_states and motor_command of a simulated pull-up run, in the recorder's
    layout (each command carries the stamp of the sample it answers)."""
    t, x, torque = _pull_up(seconds, with_torque=True)
    if quantize:
        x = x.copy()
        x[:, [0, 2, 4]] = np.round(x[:, [0, 2, 4]] / COUNT) * COUNT
    path = tmp_path / "pull_up.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/JointState",
                                        full_definition("sensor_msgs/msg/JointState"))
        for index, (time, state) in enumerate(zip(t, x)):
            ns = int(round(time * 1e9))
            if index + 1 < len(t):
                writer.write_message("/motor_command", schema, {
                    "header": {"stamp": {"sec": ns // 10 ** 9, "nanosec": ns % 10 ** 9},
                               "frame_id": ""},
                    "name": ["alpha", "beta"], "position": [], "velocity": [],
                    "effort": [torque[index + 1], 0.0]}, log_time=ns)
            writer.write_message("/motor_states", schema, {
                "header": {"stamp": {"sec": ns // 10 ** 9, "nanosec": ns % 10 ** 9},
                           "frame_id": ""},
                "name": ["theta", "alpha", "beta"],
                "position": [state[0], state[2] + ENCODER_ZERO, state[4]],
                "velocity": [], "effort": []}, log_time=ns)
        writer.finish()
    return path


def test_a_recorded_pull_up_run_gives_the_element(tmp_path, capsys):
    recording = _recording(tmp_path)
    out = tmp_path / "estimate.json"
    assert identify_main([str(recording), "--description", _description(tmp_path, 9.81),
                 "--noise", "1e-9", "--window", "5", "--json", str(out)]) == 0
    estimate = json.loads(out.read_text())
    assert estimate["gamma"] == pytest.approx(P.gamma, rel=0.01)
    assert estimate["k"] == pytest.approx(P.k, rel=0.10)
    assert estimate["b"] == pytest.approx(P.b, rel=0.10)
    assert "gamma = " in capsys.readouterr().out


def test_with_the_motor_torques_a_quantized_recording_meets_table_5_2(tmp_path, capsys):
    recording = _recording(tmp_path, quantize=True)
    out = tmp_path / "estimate.json"
    assert identify_main([str(recording), "--load", "motor", "--description",
                          _description(tmp_path, 9.81), "--json", str(out)]) == 0
    estimate = json.loads(out.read_text())
    assert estimate["gamma"] == pytest.approx(P.gamma, rel=0.01)
    assert estimate["k"] == pytest.approx(P.k, rel=0.10)
    assert estimate["b"] == pytest.approx(P.b, rel=0.10)


@pytest.mark.parametrize("case, words", [("no gravity", "g is 0"),
                                         ("missing", "no such bag folder or .mcap file"),
                                         ("too short", "needs at least 200"),
                                         ("even window", "--window 40: expected an odd"),
                                         ("long smoothing", "--smoothing 801: expected")])
def test_bad_input_is_refused_by_name(tmp_path, capsys, case, words):
    description = _description(tmp_path, 0.0 if case == "no gravity" else 9.81)
    recording = (tmp_path / "none.mcap" if case == "missing"
                 else _recording(tmp_path, 0.1 if case == "too short" else 2.0))
    options = {"even window": ["--window", "40"],
               "long smoothing": ["--smoothing", "801"]}.get(case, [])
    assert identify_main([str(recording), "--description", description, *options]) == 2
    assert words in capsys.readouterr().err


@pytest.mark.parametrize("start", [(0.8, 1.2, 0.9, +0.3), (1.2, 0.8, 1.1, -0.3)])
def test_the_recursive_gauss_newton_finds_the_element_from_a_wrong_start(start):
    """From 14-bit data, the force read at the motor, every parameter started wrong (k, b
    20 % off, gamma 10 %, eps_0 as after a new encoder zero): after 30 s k and b are
    within Table 5.2's 10 %, gamma within 2 % (twice its 1 %)."""
    from ubhand_control.core.identification import RecursiveElementEstimator

    t, x, torque = _pull_up(30.0, with_torque=True)
    theta = np.round(x[:, 0] / COUNT) * COUNT
    alpha = np.round(x[:, 2] / COUNT) * COUNT + ENCODER_ZERO
    window = 21
    force = motor_side_load(t, alpha, torque, P, window)
    eps = compression(theta, alpha, P)
    rate = np.gradient(eps, DT)
    weights, half = smoothing_kernel(window), window // 2
    eps_0 = P.gamma * P.r_m * ENCODER_ZERO
    k, b, gamma, offset = start
    online = RecursiveElementEstimator(ElementEstimate(k * P.k, b * P.b, gamma * P.gamma,
                                                       eps_0 + offset, 0.0))
    for i in range(60, len(t) - 60):
        if force[i - half:i + half + 1].min() > online.loaded:
            online.update(t[i], force[i], eps[i - half:i + half + 1],
                          rate[i - half:i + half + 1], weights)
    final = online.estimate
    assert final.k == pytest.approx(P.k, rel=0.10)
    assert final.b == pytest.approx(P.b, rel=0.10)
    assert final.gamma == pytest.approx(P.gamma, rel=0.02)
