"""Output-tension controllers of a tendon-sheath transmission (thesis 3.6), 1 ms, per tendon.

Friction compensator, eq. (3.25)-(3.26), with e = T_s - T_out::

    f_act = T_s exp(nu sign(e))                                     |e| >= e_th   (3.25)
    f_act = T_s (1 + (|e| / e_th) (exp(nu sign(e)) - 1))            |e| <  e_th   (3.26)

The printed (3.26), T_s (1 + |e|/e_th exp(nu sign e)), jumps from 2 T_s e^(+-nu) to
T_s e^(+-nu) at the layer's edge; the form above is the continuous one that the text
describes (the layer blends the set-point, e = 0, into the full compensation at
|e| = e_th). ``nu`` may be over-estimated to also reject a moving environment (3.6.1).

Optimal controller (3.6.2, Fig. 3.17): a state observer and a state feedback, each from a
continuous algebraic Riccati equation on the linear three-mass model (3.21)-(3.22) of the
rig (environment spring folded into A):

* feedback K minimises the integral of w_r^2 + D2^2 u^2 (3.31), w = T_out = E x, with
  x_r = x_s - Q w_d (3.33); u = u_ref w_d - K x_r. The thesis takes Q = E^+; that state is
  no equilibrium of the rig, and with it the static gain from w_d to w is far from 1
  (``pseudo_inverse_static_gain``), so Q here is E's right inverse on the equilibria,
  with the input u_ref w_d that holds it (the feedforward that (3.33) implies);
* observer gain L from the dual CARE, process noise entering through H (the disturbances
  F_env and F_f, eq. (3.30)) and measurement weight R_y; the disturbances are observer
  states too, and it is discretised exactly (zero-order hold of u and y over each
  period), so it stays stable at 1 kHz although the tendon mode sqrt(2 k / m3) lies far
  above the sampling rate.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, pinv, solve_continuous_are


class FrictionCompensator:
    """Eq. (3.25), or (3.26) when ``boundary_layer`` > 0.

    Parameters
    ----------
    nu : float
        mu L / R used by the compensator (over-estimate to reject environment motion).
    boundary_layer : float
        e_th [N]; 0 gives the switching law (3.25).
    force_limit : float
        Largest actuator force [N].
    """

    def __init__(self, nu: float, boundary_layer: float = 0.0, force_limit: float = math.inf):
        if nu < 0 or boundary_layer < 0 or not force_limit > 0:
            raise ValueError("friction compensator needs nu >= 0, boundary_layer >= 0, "
                             "force_limit > 0")
        self.nu = nu
        self.boundary_layer = boundary_layer
        self.force_limit = force_limit

    def reset(self) -> None:
        """The compensator is static: nothing to reset."""

    def update(self, measured: float, reference: float, dt: float) -> float:
        """Actuator force [N] for the measured output tension and the set-point T_s [N]."""
        error = reference - measured
        full = math.exp(self.nu * math.copysign(1.0, error)) if error != 0.0 else 1.0
        if abs(error) >= self.boundary_layer:
            force = reference * full
        else:
            force = reference * (1.0 + abs(error) / self.boundary_layer * (full - 1.0))
        return min(max(force, -self.force_limit), self.force_limit)


class OptimalTensionController:
    """Observer + LQR state feedback, eq. (3.27)-(3.33), discretised at period ``dt``.

    The observer also estimates the disturbances d = [F_env, F_f] as slowly varying
    states (the thesis's remark that an observer of the friction force improves the
    estimate), and the reference state and input are those of the equilibrium that
    gives w = w_d under the estimated d, so a constant friction or load leaves no
    steady-state error.

    Parameters
    ----------
    A, B, H, C, E : ndarray
        The linear three-mass model (see :func:`ubhand_description.models.three_mass.linear_model`),
        shapes (6, 6), (6, 1), (6, 2), (m, 6), (1, 6): C has one row per measured signal
        (m = 4 on the rig; the hand measures [x1, T_in], m = 2).
    d2 : float
        Control weight D2 of eq. (3.31): smaller tracks tighter and pushes harder.
    measurement_weights : sequence of m floats
        Diagonal of the observer's measurement weight, per row of C (positions [m^2],
        tensions [N^2]).
    disturbance_weights : sequence of 2 floats
        Process weights of the disturbance states (F_env, F_f) [N^2 s^-1]: how fast the
        observer lets them move.
    dt : float
        Controller period [s].
    force_limit : float
        Largest actuator force [N].
    """

    def __init__(self, A, B, H, C, E, d2: float, measurement_weights, disturbance_weights,
                 dt: float, force_limit: float = math.inf):
        A, B, H, C, E = (np.asarray(m, dtype=float) for m in (A, B, H, C, E))
        n, nd = A.shape[0], H.shape[1]
        P = solve_continuous_are(A, B, E.T @ E, np.array([[d2 ** 2]]))
        self.K = B.T @ P / d2 ** 2                                # (1, n)
        # Observer of z = [x; d] with d' = 0 driven by process noise.
        Az = np.block([[A, H], [np.zeros((nd, n + nd))]])
        Bz = np.vstack([B, np.zeros((nd, 1))])
        Cz = np.hstack([C, np.zeros((C.shape[0], nd))])
        Gz = np.vstack([H, np.eye(nd)])
        Wz = Gz @ np.diag(np.asarray(disturbance_weights, dtype=float)) @ Gz.T
        Ry = np.diag(np.asarray(measurement_weights, dtype=float))
        S = solve_continuous_are(Az.T, Cz.T, Wz, Ry)
        self.L = S @ Cz.T @ np.linalg.inv(Ry)                     # (n + nd, 4)
        # Reference equilibrium: [A B; E 0] [x; u] = [-H d; w_d], solved once for each
        # unit right-hand side.
        system = np.block([[A, B], [E, np.zeros((1, 1))]])
        rhs = np.zeros((n + 1, 1 + nd))
        rhs[n, 0] = 1.0
        rhs[:n, 1:] = -H
        self._reference_map = np.linalg.solve(system, rhs)       # (n + 1, 1 + nd)
        closed = B @ self.K - A
        # The thesis's plain set-point term Q = E^+ (3.33), for comparison: its static gain.
        self.pseudo_inverse_static_gain = float(
            (E @ np.linalg.solve(closed, B @ self.K @ pinv(E)))[0, 0])
        # Exact ZOH discretisation of z' = (Az - L Cz) z + Bz u + L y.
        m = 1 + C.shape[0]
        block = np.zeros((n + nd + m, n + nd + m))
        block[:n + nd, :n + nd] = Az - self.L @ Cz
        block[:n + nd, n + nd:] = np.hstack([Bz, self.L])
        phi = expm(block * dt)
        self._Ad, self._Bd = phi[:n + nd, :n + nd], phi[:n + nd, n + nd:]
        self.closed_loop_poles = np.linalg.eigvals(A - B @ self.K)
        self.observer_poles = np.linalg.eigvals(Az - self.L @ Cz)
        self.dt = dt
        self.force_limit = force_limit
        self._n, self._nd = n, nd
        # The first estimate: the state nearest the first measurement, at rest.
        self._initial_map = pinv(C)
        self.reset()

    def reset(self) -> None:
        """The estimate restarts from the next measurement."""
        self._z = None
        self._u = 0.0
        self._y = None

    def take_over(self, other: "OptimalTensionController") -> None:
        """Continue from ``other``'s estimate (a controller of the same plant at another
        operating point, in gain scheduling)."""
        self._z = None if other._z is None else other._z.copy()
        self._u, self._y = other._u, None if other._y is None else other._y.copy()

    @property
    def estimate(self) -> np.ndarray:
        """State and disturbance estimate [x (6), F_env, F_f], shape (8,)."""
        return np.zeros(self._n + self._nd) if self._z is None else self._z.copy()

    def update(self, measured: np.ndarray, reference: float, dt: float) -> float:
        """Actuator force [N] from the measurements y (the rows of C, e.g. [x1, x2, T_in,
        T_out] on the rig) and the set-point w_d [N].

        ``dt`` must be the design period (the observer is discretised for it).
        """
        y = np.asarray(measured, dtype=float)
        if abs(dt - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"optimal tension controller was discretised for dt = {self.dt} s, "
                             f"called with {dt} s")
        if self._z is None:
            self._z = np.zeros(self._n + self._nd)
            self._z[:self._n] = self._initial_map @ y
        else:
            self._z = self._Ad @ self._z + self._Bd @ np.concatenate([[self._u], self._y])
        self._y = y
        x_hat, d_hat = self._z[:self._n], self._z[self._n:]
        target = self._reference_map @ np.concatenate([[reference], d_hat])
        u = target[self._n] - float((self.K @ (x_hat - target[:self._n]))[0])
        self._u = min(max(u, -self.force_limit), self.force_limit)
        return self._u
