"""The joint control task loads its compiled code when it starts, not at the first
sample after the supervisor enables the outputs (held samples never run the
controller; measured in the chain's loop, the kernel's first call took 2-10 ms and the
supervisor saw motor_states silent and disabled the outputs again)."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from rclpy.parameter import Parameter

from conftest import ROOT
from ubhand_control.core.controllers import build
from ubhand_control.nodes.joint_control_node import JointControlNode

pytest.importorskip("numba")

FIRST_SAMPLE = """
import json, sys
import numpy as np
import rclpy
from numba.core.registry import CPUDispatcher
from rclpy.context import Context
from node_support.messages import PartialState
from ubhand_control.nodes.joint_control_node import JointControlNode

def loaded():
    return {(m.__name__, k): len(d.signatures) for m in list(sys.modules.values())
            if m is not None and m.__name__.startswith(("ubhand_", "daq_bridge"))
            for k, d in list(vars(m).items()) if isinstance(d, CPUDispatcher)}

context = Context()
rclpy.init(context=context)
results = {}
for config in sys.argv[1:]:
    node = JointControlNode(context=context, cli_args=["--ros-args", "--params-file", config])
    controller = node.controller
    started = loaded()
    n = len(controller.measured_names)
    values = {f: np.linspace(0.01, 0.02, n) for f in controller.measured_fields}
    reference = controller.reference({f: np.full(len(controller.reference_names), 0.03)
                                      for f in controller.reference_fields})
    if controller.partial:
        controller.update(PartialState(np.ones(n, bool), values, []), reference,
                          np.full(n, controller.period))
    else:
        controller.update(values, reference, controller.period)
    after = loaded()
    results[config] = {"loaded_at_start": sum(started.values()),
                       "loaded_by_the_first_sample": sorted(
                           f"{m}.{k}" for (m, k), v in after.items() if v > started.get((m, k), 0))}
    node.destroy_node()
print(json.dumps(results))
"""

CONFIGS = ["config/dlr_joint.yaml", "config/ub_hand.yaml", "config/tendon_rig.yaml",
           "config/pendulum.yaml"]


def test_the_first_sample_after_start_up_loads_no_compiled_code():
    """In a fresh interpreter (nothing compiled yet) each configuration's controller,
    once its node is built, runs its first sample without numba loading anything."""
    result = subprocess.run([sys.executable, "-c", FIRST_SAMPLE, *CONFIGS], cwd=ROOT,
                            capture_output=True, text=True, timeout=300,
                            env=os.environ.copy())
    assert result.returncode == 0, result.stderr
    results = json.loads(result.stdout.splitlines()[-1])
    assert results["config/dlr_joint.yaml"]["loaded_at_start"] > 0   # the PID kernel
    for config in CONFIGS:
        assert results[config]["loaded_by_the_first_sample"] == [], (config, results[config])


def test_the_rehearsal_leaves_the_controller_as_it_was_built(context):
    """The rehearsal runs on a copy: the node's controller answers its first real
    samples as one built from the same parameters and never run (the PID's velocity
    filter starts at rest, not from the rehearsal's zero reading)."""
    node = JointControlNode(context=context, parameter_overrides=[
        Parameter("actuator_pid.kd", value=0.5)],
        cli_args=["--ros-args", "--params-file", str(ROOT / "config" / "dlr_joint.yaml")])
    try:
        never_run = build(node.config)
        measured = {"position": np.array([0.2, -0.1])}
        reference = never_run.reference({f: np.array([0.3, 0.1])
                                         for f in never_run.reference_fields})
        for _ in range(3):
            np.testing.assert_array_equal(node.controller.update(measured, reference, 0.001),
                                          never_run.update(measured, reference, 0.001))
    finally:
        node.destroy_node()
