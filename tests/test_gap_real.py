"""sim2real on real measurements nobody on this project made: the DFKI pendulum
(``tests/data/dfki_simple_pendulum``, its README says what the runs are)."""
import json
from pathlib import Path

import pytest

from tendon_sim.gap import cli

DATA = Path(__file__).parent / "data" / "dfki_simple_pendulum"
# The publishers' identification (system_identification.txt): the nominal is theirs
# without its Coulomb term and offset, so the drive's m_g = m cx g.
J, M_CX, F_V, F_C = 6.259e-2, 1.022e-1, 4.707e-2, 1.839e-1
G = 9.81


@pytest.fixture(scope="module")
def diagnosis(tmp_path_factory):
    out = tmp_path_factory.mktemp("dfki")
    params = out / "params.yaml"
    params.write_text(f"model: drive\nparams: {{J: {J}, k_u: 1.0, F_v: {F_V}, "
                      f"m_g: {M_CX * G}}}\n")
    code = cli.main(["diagnose", str(DATA / "energy_shaping.csv"),
                     "--holdout", str(DATA / "pd_system_identification.csv"),
                     "--model", "drive", "--params", str(params),
                     "--columns", "t=time,u=torque,q=position,q_dot=velocity",
                     "--out", str(out / "diagnosis")])
    assert code == 0
    return json.loads((out / "diagnosis" / "diagnosis.json").read_text())


def test_the_real_pendulum_misses_the_coulomb_friction_at_its_joint(diagnosis):
    """Fitted on the energy-shaping swing-up, checked on the publishers' own
    identification run: the verdict is the Coulomb friction at the joint, of about the
    size the publishers identified (their atan(100 q') law is ours to within the sign's
    smoothing), and it closes a share of the gap on the run it was not fitted on."""
    verdict = diagnosis["verdict"]
    assert (verdict["effect"], verdict["location"]) == ("coulomb_friction", "joint")
    assert verdict["params"]["F_c"] == pytest.approx(F_C, rel=0.25)
    assert verdict["gap_closed"] >= 0.1
    ranked = [c for c in diagnosis["candidates"] if c["effect"] == "coulomb_friction"]
    assert ranked[0]["holdout_gap_closed"] == pytest.approx(verdict["gap_closed"])

