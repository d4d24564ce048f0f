"""sim2real on real measurements nobody on this project made: the DFKI pendulum
(``tests/data/dfki_simple_pendulum``, its README says what the runs are)."""
import contextlib
import io
import json
from pathlib import Path

import pytest

from tendon_sim.gap import cli

DATA = Path(__file__).parent / "data" / "dfki_simple_pendulum"


def _diagnose(out: Path) -> tuple[dict, str]:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = cli.main(["diagnose", str(DATA / "energy_shaping.csv"),
                         "--holdout", str(DATA / "pd_system_identification.csv"),
                         "--model", "drive", "--params", str(DATA / "drive.yaml"),
                         "--columns", "t=time,u=torque,q=position,q_dot=velocity",
                         "--out", str(out)])
    assert code == 0
    return json.loads((out / "diagnosis.json").read_text()), printed.getvalue()


@pytest.fixture(scope="module")
def diagnosis(tmp_path_factory):
    return _diagnose(tmp_path_factory.mktemp("dfki") / "diagnosis")


def test_the_verdict_is_chosen_on_train_and_reported_on_the_run_the_publishers_used(
        diagnosis):
    """Fitted on the first 70 % of the energy-shaping swing-up, chosen on its last 30 %,
    reported on the publishers' own identification run: the verdict is the eligible
    candidate that closes most of the validation gap (not of the holdout's), and the
    printed line gives both figures. (Ranked on the holdout, as before, the verdict was
    the Coulomb friction, which closes 36 % of the holdout gap but none of the
    validation part's: the holdout had chosen it.)"""
    result, printed = diagnosis
    verdict = result["verdict"]
    eligible = [c for c in result["candidates"] if not c["at_bound"] and not c["negligible"]]
    best = max(eligible, key=lambda c: c["validation_gap_closed"])
    assert (verdict["effect"], verdict["location"]) == (best["effect"], best["location"])
    assert verdict["selection_gap_closed"] == pytest.approx(best["validation_gap_closed"])
    assert verdict["selection_gap_closed"] >= 0.1
    coulomb = next(c for c in result["candidates"] if c["effect"] == "coulomb_friction")
    assert coulomb["validation_gap_closed"] < best["validation_gap_closed"]
    assert (f"closes {100 * verdict['gap_closed']:.0f} % of the holdout gap (chosen on "
            f"TRAIN's validation part, where it closed "
            f"{100 * verdict['selection_gap_closed']:.0f} %)") in printed
