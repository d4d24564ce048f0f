"""The plants the plant node can simulate, built from validated node parameters.

* ``dlr_joint``: eq. (5.40)-(5.42), actuators ``alpha``, ``beta`` (motor torques),
  outputs ``theta``, ``alpha``, ``beta`` [rad];
* ``tendon_rig``: the tendon-sheath rig of Fig. 3.13, the three-mass model (3.17)-(3.20)
  or the lumped model (7.15)-(7.22); actuator ``x_act`` (force [N]), outputs ``x_act``,
  ``x_load`` [m] (potentiometers) and ``t_in``, ``t_out`` [N] (load cells); a constant
  ``load_force`` d on the load;
* ``pendulum``: the rotary inverted pendulum of 7.4 (:mod:`.pendulum`), actuator ``v``
  (motor voltage [V]), outputs ``alpha`` (arm, its potentiometer) and ``theta``
  (pendulum from upright, its encoder) [rad];
* ``ub_hand``: the UB Hand 3 (:mod:`.hand`): actuators are the 16 tendons' motors (torque
  [N m]), outputs every motor angle, tendon tension and hinge angle; optionally the
  fingertip pads press on a cylinder (``contact_cylinder``).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand
from ubhand_description.core.validation import ConfigError

from ubhand_description.models import dlr_joint, hand, pendulum, tendon_lumped, three_mass
from ubhand_description.models.integrators import StepDoublingStats, step_doubling
from .virtual_board import PlantModel

DEVICES = ("dlr_joint", "tendon_rig", "pendulum", "ub_hand")
TENDON_MODELS = ("three_mass", "lumped")
RIG_OUTPUTS = ("x_act", "x_load", "t_in", "t_out")
# RK4 sub-steps per 1 ms: DLR fastest mode ~600 1/s (h lambda < 0.2); three-mass tendon
# mode 1e4 rad/s (h lambda = 1.25); the lumped chain picks its own (stable_substeps).
DEFAULT_SUBSTEPS = {"dlr_joint": 4, "three_mass": 8, "pendulum": 2}


def _stepper(advance, base_steps, config: dict, budget_spent, stats):
    """``step(t, x, u, dt)`` by the plant's ``integrator``: ``advance(x, u, dt, steps)``
    with ``base_steps(dt)`` RK4 steps, or step doubling from there to ``rtol`` / ``atol``
    within the period's budget (``budget_spent()``, the node's clock; Fig. 7.2), each
    period's outcome added to ``stats``."""
    if config["integrator"] == "rk4":
        return lambda t, x, u, dt: advance(x, u, dt, base_steps(dt))

    def step(t, x, u, dt):
        x_next, report = step_doubling(lambda steps: advance(x, u, dt, steps), base_steps(dt),
                                       config["rtol"], config["atol"],
                                       budget_spent=budget_spent)
        stats.add(report)
        return x_next
    return step


def build_plant(config: dict, budget_spent: Callable[[], bool] | None = None
                ) -> tuple[PlantModel, np.ndarray]:
    """The model and its initial state for the plant node's validated parameters;
    ``budget_spent`` ends a period's step doubling (``integrator: step_doubling``)."""
    substeps = config["substeps"]
    if config["reality"] and config["device"] != "dlr_joint":
        raise ConfigError(f"plant parameter 'reality' = {config['reality']!r}: only the "
                          f"dlr_joint plant has a reality profile; leave it ''.")
    stats = StepDoublingStats() if config["integrator"] == "step_doubling" else None

    def stepper(advance, default_steps):
        base = (lambda dt: substeps) if substeps else default_steps
        return _stepper(advance, base, config, budget_spent, stats)

    if config["device"] == "ub_hand":
        return _hand_plant(config, stepper, stats)
    if config["device"] == "pendulum":
        params = pendulum.PendulumParams()
        step = stepper(lambda x, u, dt, n: pendulum.advance(x, u, params, dt, n),
                       lambda dt: DEFAULT_SUBSTEPS["pendulum"])
        model = PlantModel(step=step, output=pendulum.output, output_names=pendulum.OUTPUTS,
                           actuator_names=pendulum.INPUTS, extra_inputs=np.zeros(0),
                           params=params, integration=stats)
        alpha, theta = config["initial_positions"][:2]
        return model, np.array([alpha, theta, 0.0, 0.0])
    if config["device"] == "dlr_joint":
        params = load_dlr_joint(config["description_file"] or None).params
        if config["reality"] == "link_friction":
            friction = config["reality_friction"]

            def advance(x, u, dt, n):
                return dlr_joint.advance_with_link_friction(x, u, params, dt, n, friction)
        elif config["reality"]:
            raise ConfigError(f"plant parameter 'reality' = {config['reality']!r}: the "
                              f"dlr_joint plant knows '' (the model as it is) and "
                              f"'link_friction'.")
        else:
            def advance(x, u, dt, n):
                return dlr_joint.advance(x, u, params, dt, n)
        model = PlantModel(step=stepper(advance, lambda dt: DEFAULT_SUBSTEPS["dlr_joint"]),
                           output=dlr_joint.output, output_names=dlr_joint.OUTPUTS,
                           actuator_names=dlr_joint.ACTUATORS, extra_inputs=np.zeros(0),
                           integration=stats)
        return model, dlr_joint.rest_state(*config["initial_positions"])
    load = np.array([config["load_force"]])
    if config["tendon_model"] == "three_mass":
        params = three_mass.ThreeMassParams()
        step = stepper(lambda x, u, dt, n: three_mass.advance(x, u, params, dt, n),
                       lambda dt: DEFAULT_SUBSTEPS["three_mass"])
        model = PlantModel(step=step, output=lambda x: three_mass.output(x, params),
                           output_names=RIG_OUTPUTS, actuator_names=("x_act",),
                           extra_inputs=load, integration=stats)
        return model, three_mass.equilibrium(config["initial_tension"], params)
    params = tendon_lumped.LumpedTendonParams()
    step = stepper(lambda x, u, dt, n: tendon_lumped.advance(x, u, params, dt, n),
                   lambda dt: tendon_lumped.stable_substeps(params, dt))
    model = PlantModel(step=step, output=lambda x: tendon_lumped.output(x, params),
                       output_names=RIG_OUTPUTS, actuator_names=("x_act",), extra_inputs=load,
                       integration=stats)
    return model, tendon_lumped.equilibrium(config["initial_tension"], params)


def _hand_plant(config: dict, stepper, stats) -> tuple[PlantModel, np.ndarray]:
    description = load_hand(config["description_file"] or None)
    cylinder = config["contact_cylinder"]
    if cylinder and (len(cylinder) != 7 or cylinder[6] <= 0.0
                     or not any(cylinder[3:6])):
        raise ConfigError(f"plant parameter 'contact_cylinder' = {cylinder}: expected "
                          f"[px, py, pz, ax, ay, az, radius] (a point of the axis [m], a "
                          f"non-zero axis, radius > 0 [m]) or [] for no object.")
    contact = hand.Contact(point=tuple(cylinder[:3]), axis=tuple(cylinder[3:6]),
                           radius=cylinder[6], stiffness=config["pad_stiffness"],
                           damping=config["pad_damping"]) if cylinder else None
    params = hand.hand_params(description, contact)
    model = PlantModel(
        step=stepper(lambda x, u, dt, n: hand.advance(x, u, params, dt, n),
                     lambda dt: hand.DEFAULT_SUBSTEPS),
        output=lambda x: hand.output(x, params), output_names=hand.output_names(params),
        actuator_names=description.actuator_names,
        extra_inputs=np.zeros(3 * params.n_fingers), params=params, integration=stats)
    return model, hand.rest_state(params)
