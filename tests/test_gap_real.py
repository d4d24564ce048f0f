"""sim2real on real measurements nobody on this project made: the DFKI pendulum
(``tests/data/dfki_simple_pendulum``, its README says what the runs are)."""
import contextlib
import io
import json
from pathlib import Path

import pytest

from tendon_sim.gap import cli

DATA = Path(__file__).parent / "data" / "dfki_simple_pendulum"
F_C = 1.839e-1   # [N m], the publishers' Coulomb friction (system_identification.txt)


@pytest.fixture(scope="module")
def diagnosis(tmp_path_factory):
    out = tmp_path_factory.mktemp("dfki")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = cli.main(["diagnose", str(DATA / "energy_shaping.csv"),
                         "--holdout", str(DATA / "pd_system_identification.csv"),
                         "--model", "drive", "--params", str(DATA / "drive.yaml"),
                         "--columns", "t=time,u=torque,q=position,q_dot=velocity",
                         "--out", str(out / "diagnosis")])
    assert code == 0
    return json.loads((out / "diagnosis" / "diagnosis.json").read_text()), printed.getvalue()


def test_the_real_pendulum_misses_the_coulomb_friction_at_its_joint(diagnosis):
    """Fitted on the energy-shaping swing-up, checked on the publishers' own
    identification run: the verdict is the Coulomb friction at the joint, of about the
    size the publishers identified (their atan(100 q') law is ours to within the sign's
    smoothing), and the printed verdict says how much of the gap it closes on the run it
    was not fitted on."""
    result, printed = diagnosis
    verdict = result["verdict"]
    assert (verdict["effect"], verdict["location"]) == ("coulomb_friction", "joint")
    assert verdict["params"]["F_c"] == pytest.approx(F_C, rel=0.25)
    assert verdict["gap_closed"] >= 0.1
    assert (f"verdict: coulomb_friction at joint (F_c = {verdict['params']['F_c']:.4g}), "
            f"closes {100 * verdict['gap_closed']:.0f} % of the holdout gap") in printed

