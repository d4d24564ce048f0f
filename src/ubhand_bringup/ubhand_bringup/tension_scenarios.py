"""The tension-control experiments of Fig. 3.14-3.18 on the simulated rig.

The rig is the nonlinear three-mass model (Dahl friction, environment spring) at 1 kHz,
RK4 with 8 sub-steps (h = 125 us: |lambda| h = 1.25 for the tendon mode at 1e4 rad/s).
Scenarios, from a 2 N preload at rest:

* ``step``: T_s from 2 N to 8 N at t = 0.5 s (Fig. 3.16a, 3.18a);
* ``sine``: T_s = 5 + 3 sin(2 pi t) N (Fig. 3.16c, 3.18c);
* ``disturbance``: T_s = 5 N, a load force d = sin(4 pi (t - 2)) N from t = 2 s
  (Fig. 3.16e, 3.18e).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubhand_description.models import three_mass as tm
from ubhand_description.models.integrators import rk4

from ubhand_control.core.tension_control import FrictionCompensator, OptimalTensionController

PERIOD = 1e-3
DURATION = 4.0
SUBSTEPS = 8
SETTLE = 0.5          # RMS errors are taken after this [s]


def _step(t):
    return (2.0 if t < 0.5 else 8.0), 0.0


def _sine(t):
    return 5.0 + 3.0 * math.sin(2 * math.pi * t), 0.0


def _disturbance(t):
    return 5.0, (0.0 if t < 2.0 else math.sin(4 * math.pi * (t - 2.0)))


SCENARIOS = {"step": _step, "sine": _sine, "disturbance": _disturbance}


@dataclass(frozen=True)
class Run:
    """One closed-loop run: tracking RMS [N] and mean |u_k - u_(k-1)| [N] (chattering)."""

    rms_error: float
    chattering: float
    t: np.ndarray
    error: np.ndarray
    force: np.ndarray


def friction_compensator(p: tm.ThreeMassParams, boundary_layer: float = 0.0,
                         overestimate: float = 1.2) -> FrictionCompensator:
    """Eq. (3.25)/(3.26) with the friction over-estimated (3.6.1), limited to 50 N."""
    return FrictionCompensator(overestimate * p.nu, boundary_layer, force_limit=50.0)


def optimal_controller(p: tm.ThreeMassParams, d2: float = 0.2) -> OptimalTensionController:
    """Observer + LQR on the rig's linear model; D2 = 0.2 is the smallest weight tried
    (0.1, 0.15, 0.2, 0.3) whose 1 kHz sampled loop stays well damped on the nonlinear rig."""
    lin = tm.linear_model(p, with_environment=True)
    return OptimalTensionController(lin.A, lin.B, lin.H, lin.C, lin.E, d2=d2,
                                    measurement_weights=[1e-8, 1e-8, 1e-2, 1e-2],
                                    disturbance_weights=[1.0, 1.0], dt=PERIOD,
                                    force_limit=50.0)


def run(controller, scenario: str, p: tm.ThreeMassParams | None = None) -> Run:
    """Run ``controller`` (``update(measured, reference, dt)``) on the rig."""
    p = p or tm.ThreeMassParams()
    reference_and_load = SCENARIOS[scenario]
    controller.reset()
    x = tm.equilibrium(2.0, p)
    wants_state = isinstance(controller, OptimalTensionController)
    steps = round(DURATION / PERIOD)
    t = np.arange(steps) * PERIOD
    error, force = np.empty(steps), np.empty(steps)
    for i, ti in enumerate(t):
        reference, load = reference_and_load(ti)
        y = tm.output(x, p)
        u = controller.update(y if wants_state else y[3], reference, PERIOD)
        error[i], force[i] = reference - y[3], u
        x = rk4(tm.f, ti, x, np.array([u, load]), p, PERIOD, SUBSTEPS)
    after = t >= SETTLE
    return Run(rms_error=float(np.sqrt(np.mean(error[after] ** 2))),
               chattering=float(np.mean(np.abs(np.diff(force[after])))),
               t=t, error=error, force=force)
