"""docs/parameters.md is what the schemas say today."""
from pathlib import Path

from ubhand_bringup.parameter_docs import NODES, document

DOCS = Path(__file__).resolve().parents[3] / "docs" / "parameters.md"


def test_the_committed_parameter_reference_is_generated_from_todays_schemas():
    assert DOCS.read_text() == document(), (
        "docs/parameters.md is stale: run .venv/bin/python -m ubhand_bringup.parameter_docs "
        "> docs/parameters.md")


def test_every_node_executable_with_parameters_is_documented():
    documented = {executable for _, executable, _ in NODES}
    assert {"plant", "daq_bridge", "joint_control", "kinematics", "trajectory", "glove",
            "supervisor", "recorder"} <= documented
    text = document()
    assert "`actuator_pid.kp`" in text and "`pendulum_swing_up.catch_angle`" in text
