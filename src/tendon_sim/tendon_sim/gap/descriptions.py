"""What a built-in model's signals and parameters are: units, meaning, sign and zero
conventions, which parameters the diagnosis can tell apart and which the dynamics never
use. ``sim2real models`` prints it, ``sim2real init`` writes a nominal YAML from it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import yaml


@dataclass(frozen=True)
class Quantity:
    """A signal or a parameter: its unit (SI) and what it is."""

    unit: str
    meaning: str


@dataclass(frozen=True)
class ModelDescription:
    """One model in words: its equations, every input and output (``signals``), every
    parameter (``params``), and a sketch of its coordinates."""

    equations: str
    signals: Mapping[str, Quantity]
    params: Mapping[str, Quantity]
    figure: str = ""


DESCRIPTIONS = {
    "drive": ModelDescription(
        equations="J q'' = k_u u - F_v q' - m_g sin(q)",
        signals={"u": Quantity("drive unit", "input, in the drive's own unit (k_u makes it a "
                                             "torque or force); positive drives q positive"),
                 "q": Quantity("rad (m)", "joint position; with m_g > 0, q = 0 hangs down")},
        params={"J": Quantity("kg m^2 (kg)", "inertia (mass of a linear axis)"),
                "k_u": Quantity("N m per unit", "torque per unit of u"),
                "F_v": Quantity("N m s/rad", "viscous friction"),
                "m_g": Quantity("N m", "gravity torque amplitude; 0 for a horizontal or "
                                       "linear axis")}),
    "pendulum": ModelDescription(
        equations="M(q) q'' + h(q, q') + D q' + g(q) = [tau_m, 0], "
                  "tau_m = (K_m G_r / R_m) v - (K_m^2 G_r^2 / R_m) alpha' (thesis 7.5-7.9)",
        signals={"v": Quantity("V", "motor voltage; positive turns the arm to positive alpha"),
                 "alpha": Quantity("rad", "arm angle about the motor axis; its zero is "
                                          "the sensor's (nothing in the model depends on "
                                          "alpha itself)"),
                 "theta": Quantity("rad", "pendulum angle from the upward vertical: 0 "
                                          "upright, +-pi hanging down; a positive arm "
                                          "acceleration tips it from upright towards "
                                          "positive theta")},
        params={"Km": Quantity("N m/A", "motor torque constant (enters only as K_m G_r)"),
                "Rm": Quantity("ohm", "armature resistance"),
                "Gr": Quantity("1", "gear ratio (enters only as K_m G_r)"),
                "l1": Quantity("m", "arm length, motor axis to the pendulum's pivot"),
                "m1": Quantity("kg", "arm mass (Table 7.1; the equations use I1 instead)"),
                "I1": Quantity("kg m^2", "arm inertia about the motor axis"),
                "d_alpha": Quantity("N m s/rad", "arm viscous friction"),
                "l2": Quantity("m", "pivot to the pendulum's centre of mass"),
                "m2": Quantity("kg", "pendulum mass"),
                "I2": Quantity("kg m^2", "pendulum inertia about its pivot (not its centre "
                                         "of mass)"),
                "d_theta": Quantity("N m s/rad", "pendulum viscous friction")},
        figure="""\
   seen along the arm:    theta = 0 (upright)
                               |   / theta > 0: where a positive arm
                               |  /  acceleration tips it
                          -----o----- pivot at the arm's end (l1 from the motor axis)
"""),
    "dlr_joint": ModelDescription(
        equations="J_j theta'' = -b_j theta' - r_j (F_a - F_b) + T_g(theta), "
                  "J_m alpha'' = tau_alpha - b_m alpha' - c r_m F_a, "
                  "J_m beta'' = tau_beta - b_m beta' - c r_m F_b, "
                  "F = k (exp(gamma eps) - 1) + b eps' exp(gamma eps) for eps >= 0 "
                  "(thesis 5.2, 5.40-5.42)",
        signals={"tau_alpha": Quantity("N m", "torque of motor alpha; positive compresses "
                                              "element a (eps_a = r_m alpha + r_j theta)"),
                 "tau_beta": Quantity("N m", "torque of motor beta; positive compresses "
                                             "element b (eps_b = r_m beta - r_j theta)"),
                 "theta": Quantity("rad", "link angle; 0 hanging down when g > 0; element a "
                                          "pulls it negative, b positive"),
                 "alpha": Quantity("rad", "motor alpha's angle, 0 where element a just "
                                          "touches with the link at 0"),
                 "beta": Quantity("rad", "motor beta's angle, 0 where element b just "
                                         "touches with the link at 0")},
        params={"J_j": Quantity("kg m^2", "link inertia"),
                "b_j": Quantity("N m s/rad", "link viscous friction"),
                "r_j": Quantity("m", "link pulley radius"),
                "m_j": Quantity("kg", "link mass (gravity torque m_j g l_c sin theta)"),
                "l_c": Quantity("m", "pivot to the link's centre of mass"),
                "l": Quantity("m", "link length"),
                "J_m": Quantity("kg m^2", "motor inertia"),
                "b_m": Quantity("N m s/rad", "motor viscous friction"),
                "r_m": Quantity("m", "motor pulley radius"),
                "K_m": Quantity("N m/A", "motor torque constant (the inputs are torques)"),
                "g": Quantity("m/s^2", "gravity along the link's plane; 0: horizontal"),
                "backdrive": Quantity("1", "share of the element's torque on the motor: 1 "
                                           "direct drive, 0 self-locking gear"),
                "k": Quantity("N", "element's force scale, eq. (5.2)"),
                "b": Quantity("N s/m", "element's Hunt-Crossley damping, eq. (5.2)"),
                "gamma": Quantity("1/m", "element's exponent, eq. (5.2)")},
        figure="""\
   motor alpha --element a--+              +--element b-- motor beta
                            (  link pulley r_j  )
                       theta > 0: the way element b pulls the link
"""),
    "tendon_rig": ModelDescription(
        equations="m1 x1'' = f_act - b1 x1' - T_in, m2 x2'' = T_out - b2 x2' - k_env x2, "
                  "m3 x3'' = T_in - T_out - b3 x3' - F_f, "
                  "F_f' = sigma (x3' - F_f |x3'| / F_c), F_c = mu gamma (T_in + T_out) / 2 "
                  "(thesis 3.17-3.22)",
        signals={"f_act": Quantity("N", "actuator force, positive pulls the tendon"),
                 "x_act": Quantity("m", "actuator position, positive towards the actuator"),
                 "x_load": Quantity("m", "load position, positive towards the actuator, 0 "
                                         "where the environment spring is relaxed"),
                 "t_in": Quantity("N", "tendon tension at the actuator, positive stretched"),
                 "t_out": Quantity("N", "tendon tension at the load, positive stretched")},
        params={"m1": Quantity("kg", "actuator mass"),
                "m2": Quantity("kg", "load mass"),
                "m3": Quantity("kg", "tendon (one macro element)"),
                "b1": Quantity("N s/m", "actuator viscous friction"),
                "b2": Quantity("N s/m", "load viscous friction"),
                "b3": Quantity("N s/m", "tendon-sheath viscous friction"),
                "k": Quantity("N/m", "each half of the tendon"),
                "mu": Quantity("1", "tendon-sheath Coulomb coefficient (enters only as "
                                    "mu gamma)"),
                "gamma": Quantity("rad", "total bending angle of the sheath (enters only as "
                                         "mu gamma)"),
                "sigma": Quantity("N/m", "Dahl bristle stiffness"),
                "k_env": Quantity("N/m", "environment spring on the load"),
                "c_t": Quantity("N s/m", "tendon damping (0 nominal; elastic_damping fits "
                                         "it)"),
                "unilateral": Quantity("1", "1: the tendon cannot push (cable_slack sets "
                                            "it); 0 nominal"),
                "slack": Quantity("m", "slack before a unilateral tendon carries load"),
                "sheath_compliance": Quantity("m/N", "sheath compliance in series with the "
                                                     "tendon (0 nominal)")},
        figure="""\
   load m2 <--spring k-- tendon m3 in its sheath --spring k--> actuator m1
   (k_env to ground)     x positive towards the actuator       f_act pulls
"""),
}


def unused_params(model) -> tuple[str, ...]:
    """Parameters of a built-in (compiled) model that its dynamics never read: doubling
    one leaves the packed right-hand-side parameters unchanged. () for a model without
    a compiled form (a user's own, which this cannot look into)."""
    compiled = getattr(model, "compiled", None)
    if compiled is None:
        return ()
    packed = np.asarray(compiled.pack(model.params), dtype=float)
    unused = []
    for field in dataclasses.fields(model.params):
        value = getattr(model.params, field.name)
        changed = dataclasses.replace(model.params, **{field.name: 2.0 * value + 1.0})
        if np.array_equal(np.asarray(compiled.pack(changed), dtype=float), packed):
            unused.append(field.name)
    return tuple(unused)


# A joint's units by its inertia's: (force, rate, position).
_JOINT_UNITS = {"kg m^2": ("N m", "rad/s", "rad"), "kg": ("N", "m/s", "m"),
                "kg m^2 (kg)": ("N m (N)", "rad/s (m/s)", "rad (m)")}


def effect_units(model, effect: str, location: str) -> dict[str, str]:
    """Each parameter of the library's ``effect`` at ``location`` with its unit, for a
    built-in model ({} for a user's own model, or an effect the library does not have)."""
    description = DESCRIPTIONS.get(model.name)
    if description is None:
        return {}
    signal = description.signals.get(location)
    if effect in ("coulomb_friction", "stiction", "dahl_friction", "viscous_friction",
                  "offset") and location in model.joints:
        joint = model.joints[location]
        force, rate, position = _JOINT_UNITS.get(description.params[joint.inertia].unit,
                                                 ("", "", ""))
        damping = description.params.get(joint.damping)
        return {"coulomb_friction": {"F_c": force},
                "stiction": {"F_c": force, "F_s": force, "v_s": rate},
                "dahl_friction": {"F_c": force, "z_0": position},
                "viscous_friction": {"c": damping.unit if damping else f"{force}/({rate})"},
                "offset": {"tau_0": force}}[effect]
    if signal is not None:
        units = {"saturation": {"limit": signal.unit}, "time_delay": {"delay": "s"},
                 "quantization": {"step": signal.unit}, "backlash": {"width": signal.unit}}
        if effect in units:
            return units[effect]
    if effect == "parameter_mismatch":
        return {"factor": "x nominal"}
    variant = getattr(model, "variants", {}).get(effect)
    names = [k for k in variant[1] if k != "set"] if variant else [location]
    return {name: description.params[name].unit for name in names
            if name in description.params}


def describe(model) -> str:
    """The model's signals, parameters and conventions as text (``sim2real models``)."""
    description = DESCRIPTIONS.get(model.name)
    lines = [f"{model.name}"]
    if description is None:
        lines += [f"  inputs: {', '.join(model.inputs)}; outputs: {', '.join(model.outputs)}",
                  "  (no description: a user's own model)"]
        return "\n".join(lines)
    unused = set(unused_params(model))
    identifiable = set(model.mismatch or [f.name for f in dataclasses.fields(model.params)])
    lines.append(f"  {description.equations}")
    for role, names in (("inputs", model.inputs), ("outputs", model.outputs)):
        lines.append(f"  {role}:")
        for name in names:
            signal = description.signals[name]
            lines.append(f"    {name} [{signal.unit}]: {signal.meaning}")
            source = model.recording.get(name)
            if source:
                lines.append(f"      recorded by the graph as {source}")
    lines.append("  parameters (default; * = parameter_mismatch can tell it apart; "
                 "unused = the dynamics never read it):")
    for field in dataclasses.fields(model.params):
        quantity = description.params[field.name]
        mark = "unused" if field.name in unused else (
            "*" if field.name in identifiable else " ")
        lines.append(f"    {field.name} = {getattr(model.params, field.name):g} "
                     f"[{quantity.unit}] {mark}: {quantity.meaning}")
    if description.figure:
        lines += ["  coordinates:", *("    " + row for row in description.figure.splitlines())]
    return "\n".join(lines)


def nominal_yaml(model) -> str:
    """A ``--params`` file for ``model`` with its defaults, each parameter's unit and
    meaning as a comment: the file ``sim2real init`` writes for a user to fill in."""
    description = DESCRIPTIONS[model.name]
    unused = set(unused_params(model))
    lines = [f"# Nominal parameters of the {model.name} model for sim2real diagnose --params.",
             f"# {description.equations}",
             "# Edit the values to your device's; a parameter left out keeps its default.",
             yaml.safe_dump({"model": model.name}, sort_keys=False).strip(), "params:"]
    for field in dataclasses.fields(model.params):
        quantity = description.params[field.name]
        note = " (not used by the dynamics)" if field.name in unused else ""
        value = yaml.safe_dump(float(getattr(model.params, field.name))).strip()
        value = value.removesuffix("\n...").strip()
        lines.append(f"  {field.name}: {value}    # [{quantity.unit}] {quantity.meaning}{note}")
    lines += ["# A closed-loop run: declare the controller that made it, e.g.",
              "# controller: {type: pid, reference: <column>, measured: <output>, "
              "output: <input>, kp: ..., ki: ..., kd: ...}",
              "# or any loop with reset() and update(measured, reference, dt) -> command:",
              "# controller: {type: object, object: package.module:attr, parameters: {...},",
              "#              measured: [<output>, ...], reference: [<column>, ...], "
              "output: [<input>, ...]}",
              "# (this project's: object: ubhand_control.core.replayed:JointControl, with the",
              "# joint_control node's parameters)"]
    return "\n".join(lines) + "\n"
