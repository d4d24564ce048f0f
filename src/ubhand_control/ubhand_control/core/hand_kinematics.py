"""Kinematics task of the UB Hand 3 (thesis 2.2-2.3, 2.6): joints, fingertips and
impedance in, tendon and motor set-points out, for any number of hands.

Each hand is a :class:`HandModel` built from its description (so fingers of other sizes
or joint configurations need no code); :class:`HandKinematics` holds several, each with
its own name prefix, and answers by name.

Per hand, with q the J independent joints (A and A3) and T tendons:

* joints -> tendons: phi = N q, h = eq. (2.1), motor angle theta_m = (h + f / k_s) / R,
  where f are the static tendon tensions that hold q against the hinge springs and
  k_s = k / 2 the tendon's stiffness (its two halves in series): the motor winds in the
  tendon's stretch too. Rates: theta_m' = rho (N q') / R;
* static tensions for joint torques tau (eq. (2.7), F_h = J_t^T tau with J_t = dq/dh):
  N^T (rho f) = tau. A joint with a tendon of its own gives f = tau / rho; the thumb's 3
  tendons on its 2 hinge axes leave a one-dimensional null space with positive
  direction n0, and f = f_ls + lambda n0 with the smallest lambda that keeps every tendon
  at the pretension (tendons only pull);
* tendons -> joints (the estimate of 2.2.3 from motor angles): h = R theta_m - f / k_s
  with the measured tensions, eq. (2.2) per tendon, q from phi = N q by least squares;
* fingertips from the DH chains (the plant's compiled code); inverse kinematics by
  damped least squares (steps J^T (J J^T + lambda^2 I)^-1 e, clipped to the joint
  ranges), warm-started from the last solution, finished by bounded least squares when
  a bound stalls it;
* Cartesian impedance, eq. (2.3)-(2.7): tau = K_e q + J^T [K_d (p_d - p) - D_d p'] plus a
  posture term in J's null space, then tensions as above. The printed (2.6),
  J^T [K_d (p - p_0) + D_d p'] + K_e q, has the elastic term's sign reversed (with
  K_d > 0 it would push the fingertip away from p_d): with an external force F on the
  fingertip, statics tau + J^T F = K_e q give F = K_d (p - p_d) at rest, which is (2.3)
  with F_e = -F the force applied to the environment. The null-space posture term
  (I - J^T J^T+) K_n (q_n - q) keeps a redundant finger from drifting and does not change
  the Cartesian stiffness.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ubhand_description.models.hand import fingertip_kinematics
from ubhand_description.core.ub_hand import (HandDescription, moment_arm,
                                             tendon_bending_angle, tendon_displacement)


@dataclass(frozen=True)
class TendonSetpoint:
    """Per-tendon set-points, each shape (T,): motor angle [rad], its rate [rad/s], the
    tension that holds the joints statically [N]."""

    angle: np.ndarray
    rate: np.ndarray
    tension: np.ndarray


class HandModel:
    """The geometry of one hand (module docstring).

    Parameters
    ----------
    description : HandDescription
    pretension : float
        Smallest tension a set-point keeps in any tendon [N].
    """

    def __init__(self, description: HandDescription, pretension: float = 0.5):
        if not pretension >= 0.0:
            raise ValueError(f"pretension must be >= 0 N, got {pretension}")
        self.description = description
        self.pretension = pretension
        self.N = description.tendon_weights
        self.C = description.coupling
        routing = description.routing()
        self._routing = tuple(routing[key] for key in ("r", "d", "theta0", "h0"))
        self.radius = description.actuation["pulley_radius"]
        self.tendon_stiffness = description.tendon["stiffness"] / 2.0
        self.hinge_stiffness = (self.C ** 2).T @ description.hinges()["stiffness"]
        self.lower, self.upper = description.independent_range()
        self.joint_names = description.independent_names
        self.actuator_names = description.actuator_names
        self.finger_names = [f.name for f in description.fingers]
        self._fingers = {}
        for finger in description.fingers:
            rows = description.finger_rows(finger)
            C_f = self.C[rows]
            columns = np.flatnonzero(np.any(C_f != 0.0, axis=0))
            self._fingers[finger.name] = (finger, rows, C_f, columns)
        self._dh = {f.name: np.ascontiguousarray(f.dh) for f in description.fingers}
        groups = self._tendon_groups()
        lone = [len(t) == len(j) == 1 for t, j in groups]
        # (tendons, joints) of the tendons alone on their joint, each shape (k,).
        self._single = np.array([(t[0], j[0]) for (t, j), one in zip(groups, lone) if one],
                                dtype=int).reshape(-1, 2).T
        self._shared = [g for g, one in zip(groups, lone) if not one]

    # -- tendons <-> joints ------------------------------------------------------------
    def _tendon_groups(self):
        """Tendons that share joints, with the null-space direction of each group."""
        groups, seen = [], set()
        for t in range(self.N.shape[0]):
            if t in seen:
                continue
            members, joints = {t}, set(np.flatnonzero(self.N[t]))
            grew = True
            while grew:
                grew = False
                for other in range(self.N.shape[0]):
                    if other not in members and set(np.flatnonzero(self.N[other])) & joints:
                        members.add(other)
                        joints |= set(np.flatnonzero(self.N[other]))
                        grew = True
            seen |= members
            groups.append((np.array(sorted(members)), np.array(sorted(joints))))
        return groups

    def bending(self, q: np.ndarray) -> np.ndarray:
        """phi = N q [rad], shape (T,)."""
        return self.N @ np.asarray(q, dtype=float)

    def moment_arms(self, q: np.ndarray) -> np.ndarray:
        """rho [m], shape (T,)."""
        r, d, theta0, _ = self._routing
        return moment_arm(self.bending(q), r, d, theta0)

    def joint_torques(self, q: np.ndarray, tensions: np.ndarray) -> np.ndarray:
        """tau = N^T (rho f) [N m], shape (J,)."""
        return self.N.T @ (self.moment_arms(q) * np.asarray(tensions, dtype=float))

    def static_tensions(self, q: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Tendon tensions [N], shape (T,), that apply joint torques ``tau`` at ``q``.

        Returns the tensions and whether all of ``tau`` could be applied (False when a
        joint asks a single-acting tendon to push: it is held at the pretension)."""
        tau = np.asarray(tau, dtype=float)
        rho = self.moment_arms(q)
        f = np.full(self.N.shape[0], self.pretension)
        # A tendon alone on its joint (all but the thumb's): tau_j = N_tj rho_t f_t.
        tendons, joints = self._single
        f[tendons] = tau[joints] / (self.N[tendons, joints] * rho[tendons])
        feasible = bool(np.all(f[tendons] >= self.pretension))
        f[tendons] = np.maximum(f[tendons], self.pretension)
        A = self.N * rho[:, None]                                 # (T, J): tau = A^T f
        for tendons, joints in self._shared:
            block = A[np.ix_(tendons, joints)].T                   # (j, t), rank j
            # One SVD gives both the least-squares solution and the null space.
            u, sigma, vh = np.linalg.svd(block)
            rank = len(joints)
            solution = vh[:rank].T @ ((u.T @ tau[joints]) / sigma)
            if len(tendons) > len(joints):
                n0 = vh[rank]
                n0 = n0 if n0.sum() > 0 else -n0
                solution = solution + np.max((self.pretension - solution) / n0) * n0
            elif np.any(solution < self.pretension):
                feasible = False
                solution = np.maximum(solution, self.pretension)
            f[tendons] = solution
        return f, feasible

    def holding_tensions(self, q: np.ndarray) -> np.ndarray:
        """Tensions [N] that hold ``q`` against the hinge springs, shape (T,)."""
        return self.static_tensions(q, self.hinge_stiffness * np.asarray(q, dtype=float))[0]

    def tendon_setpoint(self, q: np.ndarray, q_rate: np.ndarray | None = None,
                        tensions: np.ndarray | None = None) -> TendonSetpoint:
        """Motor set-points for joint set-points ``q`` [rad] (and rates [rad/s])."""
        q = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        q_rate = np.zeros_like(q) if q_rate is None else np.asarray(q_rate, dtype=float)
        tensions = self.holding_tensions(q) if tensions is None else tensions
        h = tendon_displacement(self.bending(q), *self._routing)
        angle = (h + tensions / self.tendon_stiffness) / self.radius
        rate = self.moment_arms(q) * (self.N @ q_rate) / self.radius
        return TendonSetpoint(angle=angle, rate=rate, tension=tensions)

    def joints_from_motors(self, motor_angles: np.ndarray, tensions: np.ndarray) -> np.ndarray:
        """Independent joint angles [rad], shape (J,), from motor angles [rad] and the
        tensions at the actuators [N] (eq. (2.2), the tendon's stretch removed)."""
        h = (self.radius * np.asarray(motor_angles, dtype=float)
             - np.asarray(tensions, dtype=float) / self.tendon_stiffness)
        phi = tendon_bending_angle(h, *self._routing)
        return np.linalg.lstsq(self.N, phi, rcond=None)[0]

    # -- fingertips --------------------------------------------------------------------
    def fingertip(self, finger: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fingertip [m], shape (3,), and dp/dq over all J joints, shape (3, J)."""
        spec, rows, C_f, _ = self._fingers[finger]
        p, jacobian = fingertip_kinematics(C_f @ np.asarray(q, dtype=float), self._dh[finger],
                                           spec.base)
        return p, jacobian @ C_f

    def finger_joints(self, finger: str) -> np.ndarray:
        """Indices (into q) of the independent joints that move ``finger``."""
        return self._fingers[finger][3]

    def inverse_kinematics(self, finger: str, target: np.ndarray, q0: np.ndarray,
                           iterations: int = 30, tolerance: float = 1e-8,
                           damping: float = 1e-3) -> tuple[np.ndarray, float]:
        """Joint angles that put ``finger``'s tip at ``target`` [m] (the other joints
        kept from ``q0``), within the joint ranges; and the distance left [m].

        Damped least squares from ``q0`` (a few cheap steps from a warm start);
        ``damping`` lambda [m] keeps the steps bounded near singular postures. Clipping
        to the ranges can stall such steps on a bound (a start on the range's end), so
        an unfinished solve continues with scipy's bounded trust-region least squares. A
        target out of reach ends at the nearest reachable point found."""
        q = np.clip(np.asarray(q0, dtype=float), self.lower, self.upper)
        cols = self.finger_joints(finger)
        target = np.asarray(target, dtype=float)
        lower, upper = self.lower[cols], self.upper[cols]
        for _ in range(iterations):
            p, jac = self.fingertip(finger, q)
            error = target - p
            if error @ error < tolerance ** 2:
                return q, float(np.linalg.norm(error))
            J = jac[:, cols]
            step = J.T @ np.linalg.solve(J @ J.T + damping ** 2 * np.eye(3), error)
            q[cols] = np.clip(q[cols] + step, lower, upper)

        def residual(x):
            trial = q.copy()
            trial[cols] = x
            return self.fingertip(finger, trial)[0] - target

        def jacobian(x):
            trial = q.copy()
            trial[cols] = x
            return self.fingertip(finger, trial)[1][:, cols]

        span = upper - lower
        start = np.clip(q[cols], lower + 1e-9 * span, upper - 1e-9 * span)
        fit = least_squares(residual, start, jac=jacobian, bounds=(lower, upper),
                            xtol=1e-12, ftol=1e-12, gtol=1e-12)
        q[cols] = fit.x
        return q, float(np.linalg.norm(fit.fun))

    def impedance_torques(self, q: np.ndarray, q_rate: np.ndarray, targets: dict,
                          stiffness: np.ndarray, damping: np.ndarray,
                          posture: np.ndarray, posture_stiffness: float) -> np.ndarray:
        """Joint torques [N m], shape (J,), of eq. (2.6) (sign as derived above) for the
        fingers in ``targets`` (finger -> p_d [m]); the others hold ``posture``.

        ``stiffness``, ``damping``: K_d [N/m], D_d [N s/m], shape (3, 3)."""
        q = np.asarray(q, dtype=float)
        q_rate = np.asarray(q_rate, dtype=float)
        tau = self.hinge_stiffness * q
        posture_torque = posture_stiffness * (np.asarray(posture, dtype=float) - q)
        free = np.ones(len(q), dtype=bool)
        for finger, p_d in targets.items():
            cols = self.finger_joints(finger)
            free[cols] = False
            p, jac = self.fingertip(finger, q)
            J_f = jac[:, cols]
            force = stiffness @ (np.asarray(p_d, dtype=float) - p) - damping @ (J_f @ q_rate[cols])
            projector = np.eye(len(cols)) - J_f.T @ np.linalg.pinv(J_f.T)
            tau[cols] += J_f.T @ force + projector @ posture_torque[cols]
        tau[free] += posture_torque[free]
        return tau


class HandKinematics:
    """Several hands in one task; names are the hands' (prefixed) names.

    Parameters
    ----------
    hands : sequence of HandDescription
        Each with distinct names (give each a prefix when loading).
    pretension : float
        Smallest tendon tension of any set-point [N].
    """

    def __init__(self, hands, pretension: float = 0.5):
        self.hands = [HandModel(h, pretension) for h in hands]
        names = [n for h in self.hands for n in h.joint_names + h.actuator_names]
        if len(set(names)) != len(names):
            raise ValueError("two hands share joint or tendon names: load each with its own "
                             "prefix")

    @property
    def joint_names(self) -> list[str]:
        return [n for h in self.hands for n in h.joint_names]

    @property
    def actuator_names(self) -> list[str]:
        return [n for h in self.hands for n in h.actuator_names]

    @property
    def finger_names(self) -> list[str]:
        return [n for h in self.hands for n in h.finger_names]
