"""Identification of the DLR joint's elastic elements (thesis 5.6).

The element model with an unknown compression offset, eq. (5.116)-(5.117)::

    eps_id = gamma eps - eps_0
    F = k (exp(eps_id) - 1) + b eps' exp(eps_id)     (eps_id >= 0; 0 otherwise)

with eps = r_m alpha + r_j theta from the encoders, whose zero is wherever the system was
switched on (eps_0 absorbs it). The joint is pulled up against gravity by one element
(Fig. 5.9), so at every instant that element's torque r_j F balances the link::

    r_j F = -(J_j theta'' + b_j theta' + m_j g l_c sin(theta))

(theta = 0 hanging down, the element pulling theta negative; Table 5.1 gives J_j, b_j,
m_j, l_c). The thesis keeps only the gravity term (quasi-static runs); then b cannot be
seen at all: the damping force b eps' e^(eps_id) is (b / (k gamma)) dF/dt, some 0.2 % of
F on a 0.1 Hz run. With the link's own inertia and friction in the balance the runs can
be fast enough for b to matter, and the estimates stay unbiased.

Velocities come from the symmetric adaptive-window estimator
(:func:`adaptive_window_derivative`, offline: it looks ahead as far as back); the
link's acceleration, which a line through a window cannot give, from scipy's
Savitzky-Golay filter (cubic, ``acceleration_window`` samples): on 14-bit joint
encoder data at 1 kHz its error is what limits the force, 0.3 N RMS with 41 samples.

* :func:`identify_offline` (5.6.1): bounded nonlinear least squares (scipy) for gamma,
  k, b, eps_0, solved by variable projection: for given (gamma, eps_0) the force is
  linear in (k, b), which are found by linear least squares, so the search runs over
  two parameters only and starts from a coarse grid of gamma (no start value needed).
* :class:`RecursiveElementEstimator`: the four parameters at once by recursive
  Gauss-Newton, which finds them from a wrong start where the thesis's two stages do not.
* :class:`OnlineIdentification` (5.6.2): the two recursive least-squares estimators of
  eq. (5.118)-(5.130) with a forgetting factor, each using the other's newest estimates,
  enabled after a settling time. The printed (5.119) has the damping term's sign
  flipped: f_1 = T - k (e^eps_id - 1) - b eps' e^eps_id.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from ubhand_description.core.dlr_joint import DlrJointParams, compressions


def adaptive_window_derivative(y: np.ndarray, dt: float, noise: float,
                               max_half_width: int = 50) -> np.ndarray:
    """Derivative of uniformly sampled ``y`` by symmetric adaptive windowing.

    For each sample k the half-width n grows while the straight line through y[k-n] and
    y[k+n] stays within ``noise`` of every sample between them (Janabi-Sharifi et al.,
    the thesis's [49], made symmetric for offline use); the slope of the widest such
    line is the derivative. Slow signals get long windows (little noise), fast ones
    short windows (little lag). Shape of ``y``: (m,); returns (m,) [units of y per s].
    """
    y = np.asarray(y, dtype=float)
    m = y.size
    derivative = np.empty(m)
    for k in range(m):
        reach = min(k, m - 1 - k, max_half_width)
        best = 1 if reach >= 1 else 0
        for n in range(2, reach + 1):
            line = y[k - n] + (y[k + n] - y[k - n]) * np.arange(2 * n + 1) / (2 * n)
            if np.max(np.abs(y[k - n:k + n + 1] - line)) > noise:
                break
            best = n
        if best == 0:
            lo, hi = max(k - 1, 0), min(k + 1, m - 1)
            derivative[k] = (y[hi] - y[lo]) / ((hi - lo) * dt)
        else:
            derivative[k] = (y[k + best] - y[k - best]) / (2 * best * dt)
    return derivative


@dataclass(frozen=True)
class ElementEstimate:
    """Identified element parameters: k [N], b [N s/m], gamma [1/m], eps_0 [-]; the
    residual's RMS [N]."""

    k: float
    b: float
    gamma: float
    eps_0: float
    rms: float


def element_load(t: np.ndarray, theta: np.ndarray, p: DlrJointParams, noise: float,
                 acceleration_window: int = 41) -> np.ndarray:
    """The force the pulling element carries [N] (module docstring), with theta' from
    the adaptive window and theta'' from a Savitzky-Golay filter; shape (m,)."""
    dt = float(np.median(np.diff(t)))
    rate = adaptive_window_derivative(theta, dt, noise)
    acceleration = savgol_filter(theta, acceleration_window, 3, deriv=2, delta=dt)
    torque = -(p.J_j * acceleration + p.b_j * rate + p.m_j * p.g * p.l_c * np.sin(theta))
    return torque / p.r_j


def compression(theta: np.ndarray, alpha: np.ndarray, p: DlrJointParams) -> np.ndarray:
    """eps of the alpha element from the encoders, up to its unknown offset [m]."""
    return compressions(np.asarray(theta), np.asarray(alpha), 0.0, p)[0]


def _linear_fit(force, eps, eps_rate, gamma, eps_0):
    """k, b by linear least squares for given gamma, eps_0; and the residual."""
    e = np.exp(np.clip(gamma * eps - eps_0, -50.0, 50.0))
    engaged = gamma * eps - eps_0 >= 0.0
    columns = np.column_stack([(e - 1.0) * engaged, eps_rate * e * engaged])
    (k, b), *_ = np.linalg.lstsq(columns, force, rcond=None)
    return k, b, columns @ [k, b] - force


def motor_side_load(t: np.ndarray, alpha: np.ndarray, torque: np.ndarray,
                    p: DlrJointParams, noise: float, acceleration_window: int = 21
                    ) -> np.ndarray:
    """The force the alpha element carries, read at its motor [N], shape (m,)::

        r_m F = tau - b_m alpha' - J_m alpha''

    with ``torque`` the commanded motor torque of each sample period [N m] (held over
    the period that ends at the sample; the law holds at the sample with the mean of
    the two periods it joins). The motor's inertia is 170 times the link's smaller (J_m
    r_j / (J_j r_m)), so the same encoder noise costs the force far less than through
    the link's acceleration: 0.05 N RMS against 0.3 N on the pull-up runs of the tests.
    """
    dt = float(np.median(np.diff(t)))
    torque = np.asarray(torque, dtype=float)
    mean = torque.copy()
    mean[:-1] = 0.5 * (torque[:-1] + torque[1:])
    rate = adaptive_window_derivative(alpha, dt, noise)
    acceleration = savgol_filter(alpha, acceleration_window, 3, deriv=2, delta=dt)
    return (mean - p.b_m * rate - p.J_m * acceleration) / p.r_m


def identify_offline(t: np.ndarray, theta: np.ndarray, alpha: np.ndarray,
                     p: DlrJointParams, noise: float,
                     gamma_range: tuple[float, float] = (200.0, 5000.0),
                     loaded: float = 0.5, acceleration_window: int = 41,
                     force: np.ndarray | None = None) -> ElementEstimate:
    """gamma, k, b, eps_0 of the alpha element from a pull-up run (5.6.1).

    Parameters
    ----------
    t, theta, alpha : ndarray, shape (m,)
        Sample times [s] and encoder readings [rad] (any zero).
    p : DlrJointParams
        The link's J_j, b_j, m_j, l_c, g and the pulleys r_j, r_m (the element's fields
        are not used).
    noise : float
        Bound of the encoders' noise [rad] for the adaptive window (one count for a
        clean encoder).
    gamma_range : (float, float)
        Where gamma is searched [1/m].
    loaded : float
        Only samples where the element carries more than this force are fitted [N]
        (near zero the element is slack or barely touching: eps_0 is what decides).
    acceleration_window : int
        Savitzky-Golay window for theta'' [samples, odd]: long enough to average the
        encoder's counts, short against the run's fastest motion.
    force : ndarray, shape (m,), optional
        The element's force if known otherwise (:func:`motor_side_load`); default: from
        the link's balance (:func:`element_load`).
    """
    if force is None:
        force = element_load(t, theta, p, noise, acceleration_window)
    force = np.asarray(force, dtype=float)
    eps = compression(theta, alpha, p)
    dt = float(np.median(np.diff(t)))
    eps_rate = adaptive_window_derivative(eps, dt, p.r_m * noise + p.r_j * noise)
    use = force > loaded
    use[:50] = use[-50:] = False                 # the estimators' edges
    force, eps, eps_rate = force[use], eps[use], eps_rate[use]

    def residual(z):
        return _linear_fit(force, eps, eps_rate, z[0], z[1])[2]

    # eps_0 must keep the fitted samples engaged: eps_id = gamma eps - eps_0 >= 0.
    best = None
    for gamma in np.geomspace(*gamma_range, 25):
        eps_0 = gamma * eps.min() - 0.05
        cost = float(np.sum(residual([gamma, eps_0]) ** 2))
        if best is None or cost < best[0]:
            best = (cost, gamma, eps_0)
    _, gamma0, eps00 = best
    fit = least_squares(residual, [gamma0, eps00], x_scale=[gamma0, 1.0],
                        bounds=([gamma_range[0], -np.inf], [gamma_range[1], np.inf]))
    gamma, eps_0 = fit.x
    k, b, r = _linear_fit(force, eps, eps_rate, gamma, eps_0)
    return ElementEstimate(float(k), float(b), float(gamma), float(eps_0),
                           float(np.sqrt(np.mean(r ** 2))))


class RecursiveLeastSquares:
    """Eq. (5.128)-(5.130): Gamma <- Gamma + Q (y - u^T Gamma) with forgetting factor
    ``rho`` (0 < rho <= 1)."""

    def __init__(self, initial: np.ndarray, covariance: float, rho: float):
        self.estimate = np.asarray(initial, dtype=float).copy()
        self.covariance = covariance * np.eye(self.estimate.size)
        self.rho = rho

    def update(self, y: float, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        ru = self.covariance @ u
        gain = ru / (self.rho + u @ ru)
        self.estimate = self.estimate + gain * (y - u @ self.estimate)
        self.covariance = (self.covariance - np.outer(gain, u) @ self.covariance) / self.rho
        return self.estimate


class RecursiveElementEstimator:
    """All four parameters at once: a recursive Gauss-Newton (prediction-error) estimator
    with forgetting factor ``rho``, on the model of (5.116)-(5.117).

    Each sample linearizes F = k (e^z - 1) + b eps' e^z, z = gamma eps - eps_0, about
    the current estimate (the regressor is its gradient in [k, b, gamma, eps_0], scaled
    by ``scale``) and makes one recursive least-squares step on the prediction error.
    Unlike the two stages of :class:`OnlineIdentification` it carries the covariance
    between k and gamma, the direction along which the two stages, each making up for
    the other's error, settle 10-30 % away (README). Samples are used once ``start``
    seconds have passed and while the element carries more than ``loaded`` [N]; the
    model is evaluated as if engaged (z < 0 too), so an eps_0 far off is pulled back
    rather than skipped.
    """

    def __init__(self, initial: ElementEstimate, rho: float = 0.9995, start: float = 1.0,
                 loaded: float = 0.5, covariance: float = 1e-2,
                 scale: tuple[float, float, float, float] = (10.0, 100.0, 1000.0, 1.0)):
        self.scale = np.asarray(scale, dtype=float)
        # The step is eq. (5.128)-(5.130) on the scaled parameters with the gradient as
        # regressor: y = residual + gradient . estimate makes y - u^T Gamma the residual.
        self._rls = RecursiveLeastSquares(
            np.array([initial.k, initial.b, initial.gamma, initial.eps_0]) / self.scale,
            covariance, rho)
        self.start = start
        self.loaded = loaded

    @property
    def estimate(self) -> ElementEstimate:
        k, b, gamma, eps_0 = self._rls.estimate * self.scale
        return ElementEstimate(float(k), float(b), float(gamma), float(eps_0), float("nan"))

    def update(self, t: float, force: float, eps: float, eps_rate: float) -> ElementEstimate:
        """Take one sample (as :meth:`OnlineIdentification.update`)."""
        if t < self.start or force <= self.loaded:
            return self.estimate
        k, b, gamma, eps_0 = self._rls.estimate * self.scale
        e = np.exp(min(gamma * eps - eps_0, 50.0))
        predicted = k * (e - 1.0) + b * eps_rate * e
        slope = (k + b * eps_rate) * e
        gradient = np.array([e - 1.0, eps_rate * e, slope * eps, -slope]) * self.scale
        self._rls.update(force - predicted + gradient @ self._rls.estimate, gradient)
        return self.estimate


class OnlineIdentification:
    """The two-stage recursive estimator of 5.6.2.

    Stage 1 (5.118)-(5.121): y_1 = F, u_1 = [e^eps_id - 1, eps' e^eps_id] for Gamma_1 =
    [k, b], with eps_id from stage 2's newest gamma, eps_0. Stage 2 (5.122)-(5.127):
    y_2 = ln((F + k)/(k + b eps')), u_2 = [eps, -1] for Gamma_2 = [gamma, eps_0], with
    stage 1's newest k, b. Samples are used once ``start`` seconds have passed (the
    thesis: 1 s, the pretension being set up before that) and while the element
    carries more than ``loaded`` [N].
    """

    def __init__(self, initial: ElementEstimate, rho: float = 0.9995, start: float = 1.0,
                 loaded: float = 0.5, covariance: tuple[float, float] = (1e3, 1e2)):
        self.linear = RecursiveLeastSquares([initial.k, initial.b], covariance[0], rho)
        self.exponent = RecursiveLeastSquares([initial.gamma, initial.eps_0], covariance[1],
                                              rho)
        self.start = start
        self.loaded = loaded

    @property
    def estimate(self) -> ElementEstimate:
        (k, b), (gamma, eps_0) = self.linear.estimate, self.exponent.estimate
        return ElementEstimate(float(k), float(b), float(gamma), float(eps_0), float("nan"))

    def update(self, t: float, force: float, eps: float, eps_rate: float) -> ElementEstimate:
        """Take one sample: time [s], the element's force [N], compression [m] (any
        zero) and its rate [m/s]."""
        if t < self.start or force <= self.loaded:
            return self.estimate
        k, b = self.linear.estimate
        gamma, eps_0 = self.exponent.estimate
        e = np.exp(min(gamma * eps - eps_0, 50.0))
        self.linear.update(force, [e - 1.0, eps_rate * e])
        k, b = self.linear.estimate
        if k + b * eps_rate > 0.0:
            self.exponent.update(np.log((force + k) / (k + b * eps_rate)), [eps, -1.0])
        return self.estimate
