"""Every compiled plant model gives the numbers of the same code run by the Python
interpreter (``NUMBA_DISABLE_JIT=1``), over a few milliseconds of motion."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = """
import json, numpy as np
from ubhand_description.models import dlr_joint, pendulum, tendon_lumped, three_mass
from ubhand_description.core.dlr_joint import load_dlr_joint
cases = {
    "dlr_joint": (dlr_joint, load_dlr_joint().params, dlr_joint.rest_state(0.05, 0.3, 0.2),
                  [0.12, 0.08], 4),
    "pendulum": (pendulum, pendulum.PendulumParams(), np.array([0.0, 0.3, 1.0, -2.0]), [2.0], 2),
    "three_mass": (three_mass, three_mass.ThreeMassParams(),
                   three_mass.equilibrium(2.0, three_mass.ThreeMassParams()), [6.0, 0.5], 8),
    "lumped": (tendon_lumped, tendon_lumped.LumpedTendonParams(n=5),
               tendon_lumped.equilibrium(4.0, tendon_lumped.LumpedTendonParams(n=5)),
               [6.0, 0.5], None),
}
module, params, x, u, substeps = cases[NAME]
for _ in range(20):
    x = module.advance(x, np.array(u), params, 1e-3, substeps)
print(json.dumps(np.asarray(x).tolist()))
"""


def _run(name: str, disable_jit: bool) -> np.ndarray:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    run = subprocess.run([sys.executable, "-c", SCRIPT.replace("NAME", repr(name))], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    return np.array(json.loads(run.stdout))


@pytest.mark.parametrize("name", ["dlr_joint", "pendulum", "three_mass", "lumped"])
def test_compiled_and_interpreted_models_agree(name):
    compiled, interpreted = _run(name, False), _run(name, True)
    assert np.all(np.isfinite(compiled)) and np.any(compiled != 0.0)
    assert np.allclose(compiled, interpreted, rtol=1e-12, atol=1e-15)
