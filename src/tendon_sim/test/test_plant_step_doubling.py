"""The plant's ``integrator: step_doubling`` (thesis 7.2, Fig. 7.2): each period refined
from the fixed steps until the tolerance holds or the period's budget is spent."""
import numpy as np

from ubhand_description.models import three_mass
from tendon_sim.core.plants import DEFAULT_SUBSTEPS, build_plant
from tendon_sim.nodes.plant_node import SCHEMA

DT = 1e-3


def _config(**changes):
    config = {k: f.default for k, f in SCHEMA.items()}
    config.update({"device": "pendulum", "channel_map": "", **changes})
    return config


def _run(model, x, periods, u=np.array([3.0])):
    for i in range(periods):
        x = model.step(i * DT, x, u, DT)
    return x


def test_step_doubling_follows_the_fine_solution_of_a_stiff_tendon():
    """The three-mass rig pulled from 2 N to 5 N: its tendon mode (1e4 rad/s) makes the
    plant's fixed 8 steps a period (h lambda = 1.25) visibly inexact; refined until RK4's
    error estimate holds at the default tolerances, 200 periods stay within 1e-6 of RK4
    at 2048 steps a period, where the fixed steps are off by over 1e-5."""
    model, x0 = build_plant(_config(device="tendon_rig", integrator="step_doubling"))
    p, u = three_mass.ThreeMassParams(), np.array([5.0, 0.0])
    fine, fixed = x0.copy(), x0.copy()
    for _ in range(200):
        fine = three_mass.advance(fine, u, p, DT, 2048)
        fixed = three_mass.advance(fixed, u, p, DT, DEFAULT_SUBSTEPS["three_mass"])
    x = _run(model, x0, 200, u)
    assert np.max(np.abs(x - fine)) < 1e-6 < 1e-5 < np.max(np.abs(fixed - fine))
    stats = model.integration
    assert stats.periods == 200 and stats.unconverged == 0 and stats.budget_spent == 0
    assert stats.max_substeps > DEFAULT_SUBSTEPS["three_mass"]


def test_a_spent_budget_keeps_the_fixed_steps_and_counts_every_period():
    """A budget already spent when a period starts: no refinement, the fixed-step RK4
    solution exactly, and every period counted as stopped by the budget."""
    model, x0 = build_plant(_config(integrator="step_doubling"), budget_spent=lambda: True)
    fixed, _ = build_plant(_config())
    assert np.array_equal(_run(model, x0, 50), _run(fixed, x0, 50))
    assert model.integration.budget_spent == model.integration.unconverged == 50
    assert fixed.integration is None
