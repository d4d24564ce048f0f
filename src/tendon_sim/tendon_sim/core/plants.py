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

import numpy as np

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand
from ubhand_description.core.validation import ConfigError

from . import dlr_joint, hand, pendulum, tendon_lumped, three_mass
from .virtual_board import PlantModel

DEVICES = ("dlr_joint", "tendon_rig", "pendulum", "ub_hand")
TENDON_MODELS = ("three_mass", "lumped")
RIG_OUTPUTS = ("x_act", "x_load", "t_in", "t_out")
# RK4 sub-steps per 1 ms: DLR fastest mode ~600 1/s (h lambda < 0.2); three-mass tendon
# mode 1e4 rad/s (h lambda = 1.25); the lumped chain picks its own (stable_substeps).
DEFAULT_SUBSTEPS = {"dlr_joint": 4, "three_mass": 8, "pendulum": 2}


def _compiled_step(module, params, substeps):
    return lambda t, x, u, dt: module.advance(x, u, params, dt, substeps)


def build_plant(config: dict) -> tuple[PlantModel, np.ndarray]:
    """The model and its initial state for the plant node's validated parameters."""
    substeps = config["substeps"]
    if config["reality"] and config["device"] != "dlr_joint":
        raise ConfigError(f"plant parameter 'reality' = {config['reality']!r}: only the "
                          f"dlr_joint plant has a reality profile; leave it ''.")
    if config["device"] == "ub_hand":
        return _hand_plant(config, substeps)
    if config["device"] == "pendulum":
        params = pendulum.PendulumParams()
        model = PlantModel(step=_compiled_step(pendulum, params, substeps or DEFAULT_SUBSTEPS[
            "pendulum"]), output=pendulum.output, output_names=pendulum.OUTPUTS,
            actuator_names=pendulum.INPUTS, extra_inputs=np.zeros(0), params=params)
        alpha, theta = config["initial_positions"][:2]
        return model, np.array([alpha, theta, 0.0, 0.0])
    if config["device"] == "dlr_joint":
        params = load_dlr_joint(config["description_file"] or None).params
        steps = substeps or DEFAULT_SUBSTEPS["dlr_joint"]
        step = _compiled_step(dlr_joint, params, steps)
        if config["reality"] == "link_friction":
            friction = config["reality_friction"]

            def step(t, x, u, dt):
                return dlr_joint.advance_with_link_friction(x, u, params, dt, steps, friction)
        elif config["reality"]:
            raise ConfigError(f"plant parameter 'reality' = {config['reality']!r}: the "
                              f"dlr_joint plant knows '' (the model as it is) and "
                              f"'link_friction'.")
        model = PlantModel(step=step, output=dlr_joint.output, output_names=dlr_joint.OUTPUTS,
            actuator_names=dlr_joint.ACTUATORS, extra_inputs=np.zeros(0))
        return model, dlr_joint.rest_state(*config["initial_positions"])
    load = np.array([config["load_force"]])
    if config["tendon_model"] == "three_mass":
        params = three_mass.ThreeMassParams()
        model = PlantModel(step=_compiled_step(three_mass, params, substeps or DEFAULT_SUBSTEPS[
            "three_mass"]), output=lambda x: three_mass.output(x, params),
            output_names=RIG_OUTPUTS, actuator_names=("x_act",), extra_inputs=load)
        return model, three_mass.equilibrium(config["initial_tension"], params)
    params = tendon_lumped.LumpedTendonParams()
    model = PlantModel(
        step=lambda t, x, u, dt: tendon_lumped.advance(x, u, params, dt, substeps or None),
        output=lambda x: tendon_lumped.output(x, params), output_names=RIG_OUTPUTS,
        actuator_names=("x_act",), extra_inputs=load)
    return model, tendon_lumped.equilibrium(config["initial_tension"], params)


def _hand_plant(config: dict, substeps: int) -> tuple[PlantModel, np.ndarray]:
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
        step=lambda t, x, u, dt: hand.advance(x, u, params, dt, substeps or None),
        output=lambda x: hand.output(x, params), output_names=hand.output_names(params),
        actuator_names=description.actuator_names,
        extra_inputs=np.zeros(3 * params.n_fingers), params=params)
    return model, hand.rest_state(params)
