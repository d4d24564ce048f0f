"""Nominal models the sim-to-real diagnosis replays, behind one protocol.

A :class:`GapModel` is ``f(t, x, u, p)`` over a batch (x shape (B, n), u shape (B, m)),
an output map, a way to start the state from measured outputs, and the joints where an
unmodelled generalized force may act. The built-in models run the same compiled
right-hand sides as the plant node (:mod:`tendon_sim.core`). A user's own model is any
object with these attributes, chosen with ``--model package.module:attr``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.validation import ConfigError, Field, validate

from ubhand_description.models import dlr_joint, drive, pendulum, three_mass
from ..core.plants import DEFAULT_SUBSTEPS
from . import compiled as gap_compiled


@dataclass(frozen=True)
class Joint:
    """Where a generalized force enters: position and velocity state indices, the
    parameter holding its inertia (the force is divided by it unless the model gives
    ``inverse_mass``), and the one holding its viscous friction, if the nominal has one
    (``viscous_friction`` there is that parameter's mismatch, so the library offers the
    effect and not the mismatch)."""

    position: int
    velocity: int
    inertia: str
    damping: str | None = None


@dataclass(frozen=True)
class Compiled:
    """A built-in model's compiled functions for :mod:`.compiled`: ``rhs(x, u, tau, q)``
    with generalized forces tau at the joints (in the order of ``joints``), ``outputs(x,
    q)``, ``pack(params) -> q``, and how many zero inputs to append (the model's inputs
    that a recording does not have, such as the rig's disturbance)."""

    rhs: Callable
    outputs: Callable
    pack: Callable
    pad_inputs: int = 0


@dataclass(frozen=True)
class GapModel:
    """A nominal model; see the module docstring.

    Attributes
    ----------
    f : callable
        ``f(t, x, u, p) -> dx``, batched: x (B, n), u (B, m) -> (B, n).
    output : callable
        ``output(x, p) -> y``, (B, n) -> (B, n_outputs).
    initial_state : callable
        ``initial_state(y, y_dot, p) -> x``: the state consistent with measured outputs
        and their rates, (B, n_outputs) each -> (B, n).
    joints : mapping of str to Joint
        Locations for the effect library, in the order of ``inverse_mass``.
    inverse_mass : callable, optional
        ``inverse_mass(x, p) -> (B, k, k)``: accelerations of the k joints per unit
        generalized force, for a model whose inertia couples them; None: diagonal, each
        joint's ``inertia`` parameter.
    elastic : mapping of str to callable
        Parameters that are elastic-element dampings the nominal may leave at zero
        (``elastic_damping`` fits them), each with ``upper(p, h)``: the largest the
        replay's step h integrates stably.
    variants : mapping of str to (str, dict)
        Structural effects the model carries as parameters: effect name -> (location,
        {parameter: (lower, upper, initial)}), plus fixed values under ``"set"``.
    input_gain : callable
        ``input_gain(p)``: generalized force per unit of each input (scalar or (m,)),
        which sizes the force effects' bounds.
    mismatch : tuple of str, optional
        Parameters ``parameter_mismatch`` may scale (those the dynamics can tell
        apart); None: every non-zero one.
    chain : mapping of str to str, optional
        Each output's block: actuator, transmission or load.
    slack_signal : callable, optional
        ``slack_signal(y, p) -> (m,)``: least tension or compression, for the slack regime.
    compiled : Compiled, optional
        The same model compiled, for fast replay (built-in models).
    substeps : int
        RK4 steps per sample step (the plant node's for a built-in model: a stiff model
        needs more than one at 1 kHz).
    recording : mapping of str to str
        Where the project's graph records each signal, ``/topic.field.joint``, for an
        MCAP input (a user maps the others with ``--columns``).
    fixed : tuple of (Effect, ndarray)
        Effects that are part of this model (a corrected model, :mod:`.export`), each
        with its parameters: every replay runs them before any candidate.
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: object
    f: Callable
    output: Callable
    initial_state: Callable
    joints: Mapping[str, Joint]
    inverse_mass: Callable | None = None
    elastic: Mapping[str, Callable] = dataclasses.field(default_factory=dict)
    variants: Mapping[str, tuple] = dataclasses.field(default_factory=dict)
    input_gain: Callable = lambda p: getattr(p, "k_u", 1.0)
    mismatch: tuple[str, ...] | None = None
    chain: Mapping[str, str] | None = None
    slack_signal: Callable | None = None
    compiled: Compiled | None = None
    substeps: int = 1
    recording: Mapping[str, str] = dataclasses.field(default_factory=dict)
    fixed: tuple = ()

    def with_params(self, overrides: Mapping[str, float], source: str) -> "GapModel":
        """This model with some parameters replaced (validated: unknown names refused)."""
        fields = {f.name: Field("float") for f in dataclasses.fields(self.params)}
        values = validate(source, {**dataclasses.asdict(self.params), **overrides}, fields)
        return dataclasses.replace(self, params=type(self.params)(**values))


def _batched(compiled: Compiled, n_joints: int) -> Callable:
    """A built-in model's batched ``f(t, x, u, p)``: its compiled right-hand side row by
    row, with the inputs a recording lacks appended as zeros."""
    def f(t, x, u, p):
        if compiled.pad_inputs:
            u = np.concatenate([u, np.zeros((len(u), compiled.pad_inputs))], axis=1)
        return gap_compiled.rows(compiled.rhs, np.ascontiguousarray(x, dtype=float),
                                 np.ascontiguousarray(u, dtype=float), compiled.pack(p),
                                 n_joints)
    return f


# -- drive: one rigid axis --------------------------------------------------------------
_DRIVE_COMPILED = Compiled(drive._rhs_forced, drive._outputs, drive._packed)
DRIVE = GapModel(
    name="drive", states=drive.STATES, inputs=drive.INPUTS, outputs=drive.OUTPUTS,
    params=drive.DriveParams(), f=_batched(_DRIVE_COMPILED, 1), output=lambda x, p: x[:, :1],
    initial_state=lambda y, yd, p: np.stack([y[:, 0], yd[:, 0]], axis=1),
    joints={"joint": Joint(position=0, velocity=1, inertia="J", damping="F_v")},
    compiled=_DRIVE_COMPILED)


# -- pendulum: the Quanser rotary pendulum of chapter 7 -----------------------------------
@dataclass(frozen=True)
class GapPendulumParams:
    """The thesis's symbols of eq. (7.5)-(7.9), Table 7.1 (the sensor scalings of (7.14)
    are the board's, not the model's)."""

    Km: float = pendulum.PendulumParams.Km
    Rm: float = pendulum.PendulumParams.Rm
    Gr: float = pendulum.PendulumParams.Gr
    l1: float = pendulum.PendulumParams.l1
    m1: float = pendulum.PendulumParams.m1
    I1: float = pendulum.PendulumParams.I1
    d_alpha: float = pendulum.PendulumParams.d_alpha
    l2: float = pendulum.PendulumParams.l2
    m2: float = pendulum.PendulumParams.m2
    I2: float = pendulum.PendulumParams.I2
    d_theta: float = pendulum.PendulumParams.d_theta


def _core_pendulum(p: GapPendulumParams) -> pendulum.PendulumParams:
    return pendulum.PendulumParams(**dataclasses.asdict(p))


def _pendulum_inverse_mass(x, p):
    s, c = np.sin(x[:, 1]), np.cos(x[:, 1])
    m11 = p.I1 + p.m2 * (p.l1 ** 2 + p.l2 ** 2 * s * s)
    m12 = -p.m2 * p.l1 * p.l2 * c
    det = m11 * p.I2 - m12 * m12
    inverse = np.empty((len(x), 2, 2))
    inverse[:, 0, 0], inverse[:, 1, 1] = p.I2 / det, m11 / det
    inverse[:, 0, 1] = inverse[:, 1, 0] = -m12 / det
    return inverse


_PENDULUM_COMPILED = Compiled(pendulum._rhs_forced, pendulum._outputs,
                              lambda p: pendulum._packed(_core_pendulum(p)))
PENDULUM = GapModel(
    name="pendulum", states=pendulum.STATES, inputs=pendulum.INPUTS, outputs=pendulum.OUTPUTS,
    params=GapPendulumParams(), f=_batched(_PENDULUM_COMPILED, 2),
    output=lambda x, p: x[:, :2],
    initial_state=lambda y, yd, p: np.concatenate([y, yd], axis=1),
    joints={"alpha": Joint(0, 2, "I1", "d_alpha"), "theta": Joint(1, 3, "I2", "d_theta")},
    inverse_mass=_pendulum_inverse_mass, input_gain=lambda p: p.Km * p.Gr / p.Rm,
    # K_m and G_r enter only as their product (7.9); m1 not at all.
    mismatch=("Km", "Rm", "l1", "I1", "d_alpha", "l2", "m2", "I2", "d_theta"),
    chain={"alpha": "actuator", "theta": "load"},
    compiled=_PENDULUM_COMPILED, substeps=DEFAULT_SUBSTEPS["pendulum"],
    recording={"alpha": "/motor_states.position.alpha", "theta": "/motor_states.position.theta",
               "v": "/motor_command.effort.v"})


# -- dlr_joint: eq. (5.40)-(5.42) ---------------------------------------------------------
_DLR_DEFAULTS = load_dlr_joint().params


def _dlr_initial(y, yd, p):
    return np.stack([y[:, 0], yd[:, 0], y[:, 1], yd[:, 1], y[:, 2], yd[:, 2]], axis=1)


_DLR_COMPILED = Compiled(dlr_joint._rhs_forced, dlr_joint._outputs, dlr_joint._packed)
DLR_JOINT = GapModel(
    name="dlr_joint", states=dlr_joint.STATES, inputs=dlr_joint.INPUTS,
    outputs=dlr_joint.OUTPUTS, params=_DLR_DEFAULTS, f=_batched(_DLR_COMPILED, 3),
    output=lambda x, p: x[:, [0, 2, 4]], initial_state=_dlr_initial,
    joints={"link": Joint(0, 1, "J_j", "b_j"), "alpha": Joint(2, 3, "J_m", "b_m"),
            "beta": Joint(4, 5, "J_m", "b_m")},
    # A Hunt-Crossley b whose motor-side damping time r_m^2 b e^(gamma eps) / J_m stays
    # above a step at the top of the range (e^(gamma eps) ~ 6).
    elastic={"b": lambda p, h: p.J_m / (6.0 * p.r_m ** 2 * h)},
    mismatch=("J_j", "b_j", "r_j", "m_j", "l_c", "J_m", "b_m", "r_m", "k", "b", "gamma"),
    chain={"alpha": "actuator", "beta": "actuator", "theta": "load"},
    slack_signal=lambda y, p: np.minimum(p.r_m * y[:, 1] + p.r_j * y[:, 0],
                                         p.r_m * y[:, 2] - p.r_j * y[:, 0]),
    compiled=_DLR_COMPILED,
    substeps=DEFAULT_SUBSTEPS["dlr_joint"],
    recording={"theta": "/motor_states.position.theta", "alpha": "/motor_states.position.alpha",
               "beta": "/motor_states.position.beta",
               "tau_alpha": "/motor_command.effort.alpha",
               "tau_beta": "/motor_command.effort.beta"})


# -- tendon_rig: the three-mass tendon-sheath rig, eq. (3.17)-(3.20) -----------------------
@dataclass(frozen=True)
class GapTendonRigParams:
    """The thesis's symbols of eq. (3.17)-(3.20) (:class:`ThreeMassParams`), the
    environment spring of the rig, and the structural terms the effect library adds
    (all zero in the nominal model)."""

    m1: float = three_mass.ThreeMassParams.m1
    m2: float = three_mass.ThreeMassParams.m2
    m3: float = three_mass.ThreeMassParams.m3
    b1: float = three_mass.ThreeMassParams.b1
    b2: float = three_mass.ThreeMassParams.b2
    b3: float = three_mass.ThreeMassParams.b3
    k: float = three_mass.ThreeMassParams.k
    mu: float = three_mass.ThreeMassParams.mu
    gamma: float = three_mass.ThreeMassParams.gamma
    sigma: float = three_mass.ThreeMassParams.sigma
    k_env: float = three_mass.ThreeMassParams.k_env
    c_t: float = 0.0
    unilateral: float = 0.0
    slack: float = 0.0
    sheath_compliance: float = 0.0


def _core_rig(p: GapTendonRigParams) -> three_mass.ThreeMassParams:
    return three_mass.ThreeMassParams(**dataclasses.asdict(p))


_RIG_COMPILED = Compiled(three_mass._rhs_forced, three_mass._outputs,
                         lambda p: three_mass._packed(_core_rig(p)), pad_inputs=1)


def _rig_output(x, p):
    return gap_compiled.output_rows(_RIG_COMPILED.outputs, np.ascontiguousarray(x, dtype=float),
                                    _RIG_COMPILED.pack(p), 4)


def _stretch(tension, k, p):
    """A half-tendon's stretch for a measured tension: T / k, plus the slack a
    unilateral tendon takes up first (half of it, where the tension says only that the
    tendon is slack)."""
    if not p.unilateral:
        return tension / k
    return np.where(tension > 0.0, tension / k + p.slack, 0.5 * p.slack)


def _rig_initial(y, yd, p):
    """Tendon mass between the actuator and the load, each half stretched as its
    tension says (the mean of the two positions that gives); its friction state from the
    tendon's quasi-static balance (m3 is tiny), T_in - T_out."""
    k = p.k / (1.0 + p.k * p.sheath_compliance)
    x3 = 0.5 * ((y[:, 0] - _stretch(y[:, 2], k, p)) + (y[:, 1] + _stretch(y[:, 3], k, p)))
    v3 = 0.5 * (yd[:, 0] + yd[:, 1])
    bound = p.mu * p.gamma * np.abs(y[:, 2] + y[:, 3]) / 2.0
    friction = np.clip(y[:, 2] - y[:, 3], -bound, bound)
    return np.stack([y[:, 0], yd[:, 0], y[:, 1], yd[:, 1], x3, v3, friction], axis=1)


_STRETCH = 1e-3   # [m]: a slack length beyond a millimetre is a loose, not a slack, tendon

TENDON_RIG = GapModel(
    name="tendon_rig", states=three_mass.STATES, inputs=("f_act",),
    outputs=three_mass.OUTPUTS, params=GapTendonRigParams(), f=_batched(_RIG_COMPILED, 2),
    output=_rig_output,
    initial_state=_rig_initial,
    joints={"actuator": Joint(0, 1, "m1", "b1"), "load": Joint(2, 3, "m2", "b2")},
    # The tendon's damping acts on its macro element m3: c_t / m3 within 1 / h.
    elastic={"c_t": lambda p, h: p.m3 / h},
    # mu and gamma enter only as their product nu (3.20).
    # A softer tendon is a compliant sheath in this model: the library offers the
    # compliance (sheath_compliance) for it, not a mismatch of k.
    mismatch=("m1", "m2", "m3", "b1", "b2", "b3", "mu", "sigma", "k_env"),
    chain={"x_act": "actuator", "t_in": "transmission", "t_out": "transmission",
           "x_load": "load"},
    slack_signal=lambda y, p: np.minimum(y[:, 2], y[:, 3]),
    compiled=_RIG_COMPILED,
    substeps=DEFAULT_SUBSTEPS["three_mass"],
    recording={"x_act": "/motor_states.position.x_act", "x_load": "/motor_states.position.x_load",
               "t_in": "/motor_states.effort.x_act", "t_out": "/motor_states.effort.x_load",
               "f_act": "/motor_command.effort.x_act"},
    variants={
        "cable_slack": ("tendon", {"set": {"unilateral": 1.0},
                                   "slack": (0.0, _STRETCH, 0.1 * _STRETCH)}),
        "sheath_compliance": ("sheath", {"sheath_compliance": (
            0.0, 4.0 / three_mass.ThreeMassParams.k, 0.5 / three_mass.ThreeMassParams.k)}),
    })


MODELS = {m.name: m for m in (DRIVE, PENDULUM, DLR_JOINT, TENDON_RIG)}


def resolve_model(name: str) -> GapModel:
    """A built-in model by name, or ``package.module:attr`` for a user's own."""
    if name in MODELS:
        return MODELS[name]
    if ":" in name:
        import importlib

        module, _, attr = name.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as error:
            raise ConfigError(f"--model {name}: cannot load it ({error}). Fix: give "
                              f"package.module:attr of an importable model object.") from None
    raise ConfigError(f"--model {name}: unknown; built-in models are {sorted(MODELS)}, or give "
                      f"package.module:attr.")
