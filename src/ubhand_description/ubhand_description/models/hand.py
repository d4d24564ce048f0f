"""The UB Hand 3 plant: 16 motors, 16 tendon-sheath transmissions, the hinged fingers.

For each tendon t (T of them), on its own axis, positive towards the actuator:

* the motor with its hardware torque loop (2.5) as a force source behind a torque-speed
  line: it delivers the commanded force f_cmd = tau / R clipped to
  [-F_s (1 + v1/v0), F_s (1 - v1/v0)] (stall force F_s, no-load speed v0), on its
  reflected mass m1 with damping b1;
* the tendon in its sheath as the three-mass model of eq. (3.17)-(3.20): the motor end
  x1, the tendon's macro element x3 with Dahl friction F_f bounded by
  mu gamma_t (T_in + T_out) / 2, and, as load end, the tendon's displacement at the hinge
  x2 = h_t(phi_t) of eq. (2.1), phi = N q. Tendons pull only:
  T_in = k max(x1 - x3, 0), T_out = k max(x3 - x2, 0)::

    m1 x1'' = f - b1 x1' - T_in
    m3 x3'' = T_in - T_out - b3 x3' - F_f
    F_f'    = sigma (x3' - F_f |x3'| / F_c)                                  (3.20)

The fingers (J independent joints q; coupled joints follow through q_all = C q, locked
ones stay at 0, so they carry no state)::

    I q'' = N^T (rho(phi) T_out) - K q - D q' + tau_stop + C_f^T J_f^T F_f,tip      (2.5)

with I, K, D the hinges' inertia, stiffness and damping folded through C (C^T diag C),
rho the moment arms of eq. (2.1), tau_stop a stiff spring beyond each joint's range, and
at each fingertip an external force (an input) plus, optionally, the soft pad's
visco-elastic contact with a cylinder (a bottle): F = max(k_c delta + d_c delta', 0)
along the outward normal, delta the pad's penetration.

State ``[x1 (T), x1' (T), x3 (T), x3' (T), F_f (T), q (J), q' (J)]``; input
``[tau_motor (T) [N m], F_tip (n_fingers x 3) [N]]``. Outputs, by name: ``<tendon>_angle``
(motor angle x1 / R [rad], its potentiometer), ``<tendon>_tension`` (T_in at the actuator
[N], its load cell), ``<tendon>_joint_tension`` (T_out [N]), and every joint's hinge angle
``<joint>`` [rad] (locked and coupled included).

For fault injection a tendon can be broken (:func:`break_tendon`): it then carries no
tension. The right-hand side and its RK4 loop are compiled with numba; without numba (or with
``NUMBA_DISABLE_JIT=1``) the same Python functions run and give the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ubhand_description.core.ub_hand import (HandDescription, chain_tip, moment_arm,
                                             tendon_displacement)

from .jit import njit

# RK4 steps per 1 ms: the tendon mode sqrt(2 k / m3) = 2e4 rad/s at the defaults wants
# h lambda < 2.8; 12 steps give h lambda = 1.7.
DEFAULT_SUBSTEPS = 12
_tip = njit(cache=True)(chain_tip)
# The same forward kinematics, compiled, for the kinematics task's inner loops.
fingertip_kinematics = _tip
_displacement = njit(cache=True)(tendon_displacement)
_moment_arm = njit(cache=True)(moment_arm)


@dataclass(frozen=True)
class Contact:
    """A cylinder the fingertips' soft pads press on (the grasped object).

    Attributes
    ----------
    point : tuple of 3 floats
        A point of the cylinder's axis, hand frame [m].
    axis : tuple of 3 floats
        The axis direction (normalised here).
    radius : float
        [m].
    stiffness, damping : float
        The pad's visco-elastic law [N/m], [N s/m].
    """

    point: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius: float
    stiffness: float = 2000.0
    damping: float = 5.0


@dataclass(frozen=True)
class HandPlantParams:
    """Arrays of the hand plant, built by :func:`hand_params` from a description."""

    description: HandDescription = field(repr=False)
    N: np.ndarray             # (T, J)
    C: np.ndarray             # (M, J)
    routing: np.ndarray       # (6, T): r, d, theta0, h0, nu = mu * sheath angle, intact
    joints: np.ndarray        # (7, J): I, K, D, stop stiffness, lower, upper, unused
    scalars: np.ndarray       # m1, b1, F_s, v0, k, m3, b3, sigma, friction floor, R
    chains: np.ndarray        # (F, 4, 4) DH rows
    bases: np.ndarray         # (F, 4, 4)
    rows: np.ndarray          # (F, 4) rows of q_all per finger
    contact: np.ndarray       # point (3), axis (3), radius, k_c, d_c, enabled

    @property
    def n_tendons(self) -> int:
        return self.N.shape[0]

    @property
    def n_joints(self) -> int:
        return self.N.shape[1]

    @property
    def n_fingers(self) -> int:
        return self.chains.shape[0]

    @property
    def size(self) -> int:
        return 5 * self.n_tendons + 2 * self.n_joints


def hand_params(hand: HandDescription, contact: Contact | None = None) -> HandPlantParams:
    """The plant's arrays for ``hand``, optionally with a grasped cylinder."""
    C = hand.coupling
    hinges = hand.hinges()
    independent = hand.hinges(hand.independent_joints)
    folded = [(C ** 2).T @ hinges[key] for key in ("inertia", "stiffness", "damping")]
    joints = np.vstack(folded + [independent["limit_stiffness"], independent["lower"],
                                 independent["upper"], np.zeros(C.shape[1])])
    routing = hand.routing()
    tendon, actuation = hand.tendon, hand.actuation
    chains = np.zeros((len(hand.fingers), 4, 4))
    rows = np.zeros((len(hand.fingers), 4), dtype=np.int64)
    for i, finger in enumerate(hand.fingers):
        chains[i] = finger.dh
        rows[i] = hand.finger_rows(finger)
    contact_array = np.zeros(10)
    if contact is not None:
        axis = np.asarray(contact.axis, dtype=float)
        contact_array = np.r_[contact.point, axis / np.linalg.norm(axis), contact.radius,
                              contact.stiffness, contact.damping, 1.0]
    return HandPlantParams(
        description=hand, N=hand.tendon_weights, C=C,
        routing=np.vstack([routing["r"], routing["d"], routing["theta0"], routing["h0"],
                           tendon["friction"] * routing["sheath_angle"],
                           np.ones(len(hand.tendons))]),
        joints=joints,
        scalars=np.array([actuation["motor_mass"], actuation["motor_damping"],
                          actuation["motor_stall_force"], actuation["motor_no_load_speed"],
                          tendon["stiffness"], tendon["mass"], tendon["damping"],
                          tendon["bristle_stiffness"], 1e-6, actuation["pulley_radius"]]),
        chains=chains, bases=np.array([f.base for f in hand.fingers]), rows=rows,
        contact=contact_array)


@njit(cache=True)
def _fingertip_torques(q, qd, u_tip, C, chains, bases, rows, contact):
    """Joint torques [N m], shape (J,), of the fingertip forces: the external ones plus
    the pad's contact with the cylinder."""
    n_joints = C.shape[1]
    tau = np.zeros(n_joints)
    q_all = C @ q
    qd_all = C @ qd
    chain_q = np.empty(4)
    force = np.empty(3)
    for f in range(chains.shape[0]):
        idx = rows[f]
        for k in range(4):
            chain_q[k] = q_all[idx[k]]
        p, jac = _tip(chain_q, chains[f], bases[f])
        for k in range(3):
            force[k] = u_tip[3 * f + k]
        if contact[9] > 0.0:
            rel = p - contact[0:3]
            along = rel[0] * contact[3] + rel[1] * contact[4] + rel[2] * contact[5]
            radial = rel - along * contact[3:6]
            distance = math.sqrt(radial[0] ** 2 + radial[1] ** 2 + radial[2] ** 2)
            depth = contact[6] - distance
            if depth > 0.0 and distance > 1e-12:
                depth_rate = 0.0
                for k in range(4):
                    speed = qd_all[idx[k]]
                    depth_rate -= speed * (jac[0, k] * radial[0] + jac[1, k] * radial[1]
                                           + jac[2, k] * radial[2]) / distance
                push = contact[7] * depth + contact[8] * depth_rate
                if push > 0.0:
                    for k in range(3):
                        force[k] += push * radial[k] / distance
        # Joint torques of the chain, then through the coupling to the independent joints.
        for k in range(4):
            torque = jac[0, k] * force[0] + jac[1, k] * force[1] + jac[2, k] * force[2]
            for j in range(n_joints):
                weight = C[idx[k], j]
                if weight != 0.0:
                    tau[j] += weight * torque
    return tau


@njit(cache=True)
def _rhs_into(x, u, N, C, routing, joints, s, chains, bases, rows, contact, dx, tau):
    """The right-hand side written into ``dx`` (``tau``: joint-torque work array): the
    RK4 loop reuses its arrays, which at 12 sub-steps a millisecond costs less than
    allocating them."""
    T, J = N.shape
    m1, b1, stall, v0, k, m3, b3, sigma, floor, radius = (s[0], s[1], s[2], s[3], s[4], s[5],
                                                         s[6], s[7], s[8], s[9])
    q0, qd0 = 5 * T, 5 * T + J
    tau[:] = 0.0
    for t in range(T):
        phi = 0.0
        for j in range(J):
            phi += N[t, j] * x[q0 + j]
        # Eq. (2.1) and its moment arm: the description's functions, on one tendon.
        x2 = _displacement(phi, routing[0, t], routing[1, t], routing[2, t], routing[3, t])
        rho = _moment_arm(phi, routing[0, t], routing[1, t], routing[2, t])
        x1, v1, x3, v3, ff = x[t], x[T + t], x[2 * T + t], x[3 * T + t], x[4 * T + t]
        t_in = routing[5, t] * k * max(x1 - x3, 0.0)
        t_out = routing[5, t] * k * max(x3 - x2, 0.0)
        command = u[t] / radius
        force = min(max(command, -stall * (1.0 + v1 / v0)), stall * (1.0 - v1 / v0))
        bound = max(routing[4, t] * (t_in + t_out) / 2.0, floor)
        friction = min(max(ff, -bound), bound)
        dx[t] = v1
        dx[T + t] = (force - b1 * v1 - t_in) / m1
        dx[2 * T + t] = v3
        dx[3 * T + t] = (t_in - t_out - b3 * v3 - friction) / m3
        dx[4 * T + t] = sigma * (v3 - friction * abs(v3) / bound)
        for j in range(J):
            tau[j] += N[t, j] * rho * t_out
    pushed = contact[9] > 0.0
    for i in range(T, u.shape[0]):
        pushed = pushed or u[i] != 0.0
    if pushed:
        tau += _fingertip_torques(x[q0:q0 + J], x[qd0:qd0 + J], u[T:], C, chains, bases, rows,
                                  contact)
    for j in range(J):
        q, qd = x[q0 + j], x[qd0 + j]
        torque = tau[j] - joints[1, j] * q - joints[2, j] * qd
        if q < joints[4, j]:
            torque += joints[3, j] * (joints[4, j] - q)
        elif q > joints[5, j]:
            torque -= joints[3, j] * (q - joints[5, j])
        dx[q0 + j] = qd
        dx[qd0 + j] = torque / joints[0, j]


@njit(cache=True)
def _rhs(x, u, N, C, routing, joints, s, chains, bases, rows, contact):
    dx = np.empty_like(x)
    _rhs_into(x, u, N, C, routing, joints, s, chains, bases, rows, contact, dx,
              np.zeros(N.shape[1]))
    return dx


@njit(cache=True)
def _rk4_run(x, u, N, C, routing, joints, s, chains, bases, rows, contact, h, steps):
    x = x.copy()
    size = x.shape[0]
    k1, k2, k3, k4 = np.empty(size), np.empty(size), np.empty(size), np.empty(size)
    stage, tau = np.empty(size), np.empty(N.shape[1])
    for _ in range(steps):
        _rhs_into(x, u, N, C, routing, joints, s, chains, bases, rows, contact, k1, tau)
        for i in range(size):
            stage[i] = x[i] + 0.5 * h * k1[i]
        _rhs_into(stage, u, N, C, routing, joints, s, chains, bases, rows, contact, k2, tau)
        for i in range(size):
            stage[i] = x[i] + 0.5 * h * k2[i]
        _rhs_into(stage, u, N, C, routing, joints, s, chains, bases, rows, contact, k3, tau)
        for i in range(size):
            stage[i] = x[i] + h * k3[i]
        _rhs_into(stage, u, N, C, routing, joints, s, chains, bases, rows, contact, k4, tau)
        for i in range(size):
            x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return x


def _arrays(p: HandPlantParams):
    return (p.N, p.C, p.routing, p.joints, p.scalars, p.chains, p.bases, p.rows, p.contact)


def f(t: float, x: np.ndarray, u: np.ndarray, p: HandPlantParams) -> np.ndarray:
    """Time derivative of the state (module docstring); ``t`` is unused."""
    return _rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float), *_arrays(p))


def advance(x: np.ndarray, u: np.ndarray, p: HandPlantParams, dt: float,
            substeps: int | None = None) -> np.ndarray:
    """The state after ``dt`` [s] with ``u`` held, by ``substeps`` RK4 steps."""
    steps = substeps or DEFAULT_SUBSTEPS
    return _rk4_run(np.asarray(x, dtype=float), np.asarray(u, dtype=float), *_arrays(p),
                    dt / steps, steps)


def break_tendon(p: HandPlantParams, tendon: str) -> None:
    """Fault injection: the tendon snaps (it carries no tension from now on)."""
    p.routing[5, p.description.actuator_names.index(tendon)] = 0.0


def rest_state(p: HandPlantParams) -> np.ndarray:
    """Every joint at 0, every tendon just taut (zero tension), at rest."""
    return np.zeros(p.size)


def output_names(p: HandPlantParams) -> list[str]:
    """Names of :func:`output`'s values."""
    tendons = p.description.actuator_names
    return ([f"{t}_angle" for t in tendons] + [f"{t}_tension" for t in tendons]
            + [f"{t}_joint_tension" for t in tendons] + p.description.joint_names)


def output(x: np.ndarray, p: HandPlantParams) -> np.ndarray:
    """Motor angles [rad], T_in, T_out [N] (T each), hinge angles of all joints [rad]."""
    T, J = p.N.shape
    k, radius = p.scalars[4], p.scalars[9]
    q = x[5 * T:5 * T + J]
    x2 = tendon_displacement(p.N @ q, *p.routing[:4])
    intact = p.routing[5]
    t_in = intact * k * np.maximum(x[:T] - x[2 * T:3 * T], 0.0)
    t_out = intact * k * np.maximum(x[2 * T:3 * T] - x2, 0.0)
    return np.concatenate([x[:T] / radius, t_in, t_out, p.C @ q])


def joint_positions(x: np.ndarray, p: HandPlantParams) -> np.ndarray:
    """The independent joints' angles q [rad], shape (J,)."""
    T, J = p.N.shape
    return x[5 * T:5 * T + J].copy()
