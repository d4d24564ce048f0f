"""``controller: {type: recorded}``: a recording of the DLR graph replays in closed loop
through the joint control it was made with, read from the run's parameters file that
the recorder stored in the bag, and the plant's link friction is found.

The runs are made here, not by the replay: the plant node's own model
(``board_from_params_file`` with its reality profile) under the joint control kind the
graph's configuration names (``config/dlr_joint.yaml``: ``actuator_pid`` with the
set-point compensation of eq. (5.39)), following a 4 ms set-point, written as the
recorder writes a bag (JointState messages on ``/motor_states``, ``/motor_command`` and
``/actuator_setpoint``, metadata ``run``).
"""
import json

import numpy as np
import pytest
import yaml
from mcap_ros2.writer import Writer

from conftest import ROOT
from supervisor.core.msg_definitions import full_definition
from tendon_sim.gap import cli
from tendon_sim.nodes.plant_node import board_from_params_file
from ubhand_control.core.replayed import JointControl
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.models.dlr_joint import element_static_torques

CONFIG = ROOT / "config" / "dlr_joint.yaml"
FRICTION = 0.02          # [N m] on the link: the plant's reality profile
DT = 1e-3
SETPOINT_EVERY = 4       # samples: the kinematics task's 4 ms


def _setpoint(seed: int, n: int):
    """Motor set-points [rad] for a link angle of smooth random knots of +-0.3 rad every
    0.25 s at a pretension of 0.3 rad on both elements (eq. (5.5): compression r_m alpha
    + r_j theta and r_m beta - r_j theta), their rates and the elements' static torques."""
    p = load_dlr_joint().params
    rng = np.random.default_rng(seed)
    knots = rng.uniform(-0.3, 0.3, size=n // 250 + 3)
    theta = np.interp(np.arange(n) / 250, np.arange(len(knots)), knots)
    pretension = 0.3 * p.r_m
    alpha = (pretension - p.r_j * theta) / p.r_m
    beta = (pretension + p.r_j * theta) / p.r_m
    effort = np.array([element_static_torques(*q, p) for q in zip(theta, alpha, beta)])
    return (np.stack([alpha, beta], axis=1),
            np.stack([np.gradient(alpha), np.gradient(beta)], axis=1) / DT, effort)


def _record(path, seed: int, parameters_text: str, seconds: float = 2.0):
    """A closed-loop run of the plant with link friction, written as a bag's .mcap."""
    config = yaml.safe_load(parameters_text)["joint_control"]["ros__parameters"]
    board = board_from_params_file(CONFIG, {"reality": "link_friction",
                                            "reality_friction": FRICTION})
    n = round(seconds / DT)
    position, velocity, effort = _setpoint(seed, n)
    control = JointControl(**config)
    x = np.zeros(6)
    x[2], x[4] = position[0]
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/JointState",
                                        full_definition("sensor_msgs/msg/JointState"))
        writer.add_metadata("run", {"parameters_file": "config/dlr_joint.yaml",
                                    "parameters": parameters_text})

        def write(topic, stamp, names, **fields):
            message = {"header": {"stamp": {"sec": int(stamp),
                                            "nanosec": round((stamp % 1) * 1e9)},
                                  "frame_id": ""}, "name": names, "position": [],
                       "velocity": [], "effort": []}
            message.update({k: [float(v) for v in values] for k, values in fields.items()})
            writer.write_message(topic, schema, message, log_time=round(stamp * 1e9),
                                 publish_time=round(stamp * 1e9))

        for i in range(n):
            stamp = 100.0 + i * DT
            k = i - i % SETPOINT_EVERY
            if i == k:
                write("/actuator_setpoint", stamp, ["alpha", "beta"], position=position[k],
                      velocity=velocity[k], effort=effort[k])
            reading = board.model.output(x)
            command = control.update(reading[1:], np.concatenate(
                [position[k], velocity[k], effort[k]]), DT)
            write("/motor_states", stamp, ["theta", "alpha", "beta"], position=reading)
            write("/motor_command", stamp, ["alpha", "beta"], effort=command)
            x = board.model.step(i * DT, x, command, DT)
        writer.finish()


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recorded")
    text = CONFIG.read_text()
    _record(folder / "train.mcap", 1, text)
    _record(folder / "holdout.mcap", 2, text)
    (folder / "params.yaml").write_text("model: dlr_joint\ncontroller: {type: recorded}\n")
    return folder


def _diagnose(folder, train="train.mcap", holdout="holdout.mcap"):
    return cli.main(["diagnose", str(folder / train), "--holdout", str(folder / holdout),
                     "--model", "dlr_joint", "--params", str(folder / "params.yaml"),
                     "--out", str(folder / "out"), "--jobs", "2"])


def test_a_recording_replays_through_its_own_joint_control_and_the_friction_is_found(
        recordings):
    assert _diagnose(recordings) == 0
    result = json.loads((recordings / "out" / "diagnosis.json").read_text())
    verdict = result["verdict"]
    assert result["replay"]["method"] == "closed_loop"
    assert (verdict["effect"], verdict["location"]) == ("coulomb_friction", "link"), verdict
    assert verdict["params"]["F_c"] == pytest.approx(FRICTION, rel=0.15)
    assert verdict["gap_closed"] > 0.5
    # Scored on the commands the replayed controller gave, too.
    assert {"tau_alpha", "tau_beta"} <= set(result["nominal"]["holdout_nrmse"])


def test_runs_of_different_controllers_or_without_their_parameters_are_refused(
        recordings, tmp_path, capsys):
    other = CONFIG.read_text().replace("kp: 20.0", "kp: 25.0")
    assert other != CONFIG.read_text()
    _record(tmp_path / "other.mcap", 3, other, seconds=0.2)
    (tmp_path / "params.yaml").write_text((recordings / "params.yaml").read_text())
    (tmp_path / "train.mcap").write_bytes((recordings / "train.mcap").read_bytes())
    assert _diagnose(tmp_path, holdout="other.mcap") == 2
    assert "different joint_control parameters" in capsys.readouterr().err

    without = CONFIG.read_text().split("\njoint_control:")[0]     # the run had none
    assert "joint_control" not in yaml.safe_load(without)
    with open(tmp_path / "bare.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.add_metadata("run", {"parameters_file": "x.yaml", "parameters": without})
        writer.finish()
    assert _diagnose(tmp_path, holdout="bare.mcap") == 2
    assert "no 'joint_control: ros__parameters:' section" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_an_unknown_controller_type_names_the_three(tmp_path, capsys):
    (tmp_path / "params.yaml").write_text("model: dlr_joint\ncontroller: {type: lqr}\n")
    (tmp_path / "a.csv").write_text("t,tau_alpha,tau_beta,theta,alpha,beta\n")
    assert cli.main(["diagnose", str(tmp_path / "a.csv"), "--holdout", str(tmp_path / "a.csv"),
                     "--model", "dlr_joint", "--params", str(tmp_path / "params.yaml"),
                     "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert "controller.type 'lqr'" in error
    assert all(kind in error for kind in ("pid", "object", "recorded"))
