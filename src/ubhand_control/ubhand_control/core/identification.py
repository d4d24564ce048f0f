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
  The two places the force can be read from complement each other: the link's balance
  (:func:`element_load`, gravity the known load) gives the static curve, k, gamma and
  eps_0, within 1 % on 14-bit encoders but cannot see b; the motor's
  (:func:`motor_side_load`) resolves the fast motion, hence b, but its fit of gamma
  suffers the joint encoder's count (r_j times a count is 1.6 % of the exponent), which
  the fit's regressors carry as noise along the poorly told-apart k-gamma direction:
  3 % off. Fitted in turn (``shape``), the first's gamma and eps_0, then k and b from the
  second, all three are within 2 % (docs/identification.md).
* :class:`RecursiveElementEstimator`: the four parameters at once by recursive
  Gauss-Newton, which finds them from a wrong start where the thesis's two stages do not.
* :class:`OnlineIdentification` (5.6.2): the two recursive least-squares estimators of
  eq. (5.118)-(5.130) with a forgetting factor, each using the other's newest estimates,
  enabled after a settling time. The printed (5.119) has the damping term's sign
  flipped: f_1 = T - k (e^eps_id - 1) - b eps' e^eps_id.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.ndimage import convolve1d, minimum_filter1d
from scipy.signal import savgol_filter
from scipy.signal.windows import hann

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


def _linear_fit(force, eps, eps_rate, gamma, eps_0, smooth, use):
    """k, b by linear least squares for given gamma, eps_0 on the samples ``use``, the
    regressors through ``smooth``; and the residual."""
    e = np.exp(np.clip(gamma * eps - eps_0, -50.0, 50.0))
    engaged = gamma * eps - eps_0 >= 0.0
    columns = np.column_stack([smooth((e - 1.0) * engaged), smooth(eps_rate * e * engaged)])
    columns, force = columns[use], force[use]
    (k, b), *_ = np.linalg.lstsq(columns, force, rcond=None)
    return k, b, columns @ [k, b] - force


def motor_side_load(t: np.ndarray, alpha: np.ndarray, torque: np.ndarray,
                    p: DlrJointParams, window: int = 81) -> np.ndarray:
    """The force the alpha element carries, read at its motor and smoothed [N], (m,)::

        r_m F = tau - b_m alpha' - J_m alpha''

    with ``torque`` the commanded motor torque of each sample period [N m] (held over
    the period that ends at the sample; the law holds at the sample with the mean of
    the two periods it joins; alpha' and alpha'' are central differences). Every term
    goes through the same filter (:func:`smooth`, ``window`` samples, odd), so the result
    is that filter applied to F, exactly:
    a position servo on 14-bit encoders moves its torque by some 1 N of element force per
    count, which the motor's acceleration answers within a millisecond, far faster than
    any estimate of alpha'' can follow, but the filtered balance holds whatever the
    filter. Fit it with regressors through the same filter (:func:`identify_offline`'s
    ``smoothing``). The motor's inertia is 170 times the link's smaller (J_m r_j / (J_j
    r_m)), so encoder noise costs this force far less than :func:`element_load`.
    """
    dt = float(np.median(np.diff(t)))
    torque = np.asarray(torque, dtype=float)
    mean = torque.copy()
    mean[:-1] = 0.5 * (torque[:-1] + torque[1:])
    alpha = np.asarray(alpha, dtype=float)
    rate = np.gradient(alpha, dt)
    acceleration = np.zeros_like(alpha)
    acceleration[1:-1] = (alpha[2:] - 2.0 * alpha[1:-1] + alpha[:-2]) / dt ** 2
    return smooth(mean - p.b_m * rate - p.J_m * acceleration, window) / p.r_m


def smoothing_kernel(window: int) -> np.ndarray:
    """The weights of :func:`smooth`: a Hann window of ``window`` samples (odd), unit
    sum, shape (window,). Its side lobes are far lower than a Savitzky-Golay filter's,
    which matters on a second difference of encoder counts."""
    kernel = hann(window + 2)[1:-1]
    return kernel / kernel.sum()


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """y through :func:`smoothing_kernel` (centred, edges held), shape of y."""
    return convolve1d(np.asarray(y, dtype=float), smoothing_kernel(window), mode="nearest")


def identify_offline(t: np.ndarray, theta: np.ndarray, alpha: np.ndarray,
                     p: DlrJointParams, noise: float,
                     gamma_range: tuple[float, float] = (200.0, 5000.0),
                     loaded: float = 0.5, acceleration_window: int = 41,
                     force: np.ndarray | None = None, smoothing: int = 0,
                     shape: tuple[float, float] | None = None) -> ElementEstimate:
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
    smoothing : int
        When ``force`` went through :func:`smooth` of this many samples
        (:func:`motor_side_load`'s ``window``), the regressors (eps' a central difference)
        go through the same filter: F is linear in k and b, so the fit stays exact, and
        the encoders' counts in eps average out. 0: the regressors as they are, eps' from
        the adaptive window.
    shape : (float, float), optional
        gamma [1/m] and eps_0 known already (from another fit): only k and b are fitted.
    """
    if force is None:
        force = element_load(t, theta, p, noise, acceleration_window)
    force = np.asarray(force, dtype=float)
    eps = compression(theta, alpha, p)
    dt = float(np.median(np.diff(t)))
    if smoothing:
        def filtered(y):
            return smooth(y, smoothing)
        eps_rate = np.gradient(eps, dt)
    else:
        def filtered(y):
            return y
        eps_rate = adaptive_window_derivative(eps, dt, p.r_m * noise + p.r_j * noise)
    use = force > loaded
    if smoothing:
        # A smoothed sample is the model's only if its whole window was loaded: near slack
        # the element's force is clipped at 0 where the model's would not be.
        use = minimum_filter1d(use.astype(np.int8), smoothing, mode="nearest") > 0
    edge = max(50, smoothing)                    # the estimators' edges
    use[:edge] = use[-edge:] = False

    def residual(z):
        return _linear_fit(force, eps, eps_rate, z[0], z[1], filtered, use)[2]

    if shape is not None:
        k, b, r = _linear_fit(force, eps, eps_rate, *shape, filtered, use)
        return ElementEstimate(float(k), float(b), float(shape[0]), float(shape[1]),
                               float(np.sqrt(np.mean(r ** 2))))

    # eps_0 must keep the fitted samples engaged: eps_id = gamma eps - eps_0 >= 0.
    best = None
    for gamma in np.geomspace(*gamma_range, 25):
        eps_0 = gamma * eps[use].min() - 0.05
        cost = float(np.sum(residual([gamma, eps_0]) ** 2))
        if best is None or cost < best[0]:
            best = (cost, gamma, eps_0)
    _, gamma0, eps00 = best
    fit = least_squares(residual, [gamma0, eps00], x_scale=[gamma0, 1.0],
                        bounds=([gamma_range[0], -np.inf], [gamma_range[1], np.inf]))
    gamma, eps_0 = fit.x
    k, b, r = _linear_fit(force, eps, eps_rate, gamma, eps_0, filtered, use)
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

    def update(self, t: float, force: float, eps, eps_rate,
               weights: np.ndarray | None = None) -> ElementEstimate:
        """Take one sample (as :meth:`OnlineIdentification.update`). With ``weights``
        (shape (w,), the filter that made ``force`` from the samples around this one,
        :func:`motor_side_load`), ``eps`` and ``eps_rate`` are those w samples and the
        model's prediction and gradient go through the same filter."""
        if t < self.start or force <= self.loaded:
            return self.estimate
        weights = np.ones(1) if weights is None else weights
        eps, eps_rate = np.atleast_1d(eps), np.atleast_1d(eps_rate)
        k, b, gamma, eps_0 = self._rls.estimate * self.scale
        e = np.exp(np.minimum(gamma * eps - eps_0, 50.0))
        predicted = weights @ (k * (e - 1.0) + b * eps_rate * e)
        slope = (k + b * eps_rate) * e
        gradient = np.array([weights @ (e - 1.0), weights @ (eps_rate * e),
                             weights @ (slope * eps), -(weights @ slope)]) * self.scale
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

    def update(self, t: float, force: float, eps, eps_rate,
               weights: np.ndarray | None = None) -> ElementEstimate:
        """Take one sample: time [s], the element's force [N], compression [m] (any
        zero) and its rate [m/s]. With ``weights`` (the filter that made ``force``),
        ``eps`` and ``eps_rate`` are the samples around this one and are taken through
        that filter (exact for stage 1's linear part only)."""
        if t < self.start or force <= self.loaded:
            return self.estimate
        if weights is not None:
            eps, eps_rate = float(weights @ eps), float(weights @ eps_rate)
        k, b = self.linear.estimate
        gamma, eps_0 = self.exponent.estimate
        e = np.exp(min(gamma * eps - eps_0, 50.0))
        self.linear.update(force, [e - 1.0, eps_rate * e])
        k, b = self.linear.estimate
        if k + b * eps_rate > 0.0:
            self.exponent.update(np.log((force + k) / (k + b * eps_rate)), [eps, -1.0])
        return self.estimate


ESTIMATORS = {"gauss_newton": RecursiveElementEstimator, "two_stage": OnlineIdentification}


class StreamingIdentification:
    """Online identification of one element from the readings as they come (5.6.2),
    the force read at its motor (:func:`motor_side_load`) with the same filter.

    Each :meth:`update` takes one 1 ms sample; the sample ``window`` samples back (the
    filter is centred) goes to the estimator once every sample of its own window carried
    more than ``loaded`` (as :func:`identify_offline`'s rule), so the estimates lag the
    readings by :attr:`lag` samples (``window``). The estimator (``method``: one of
    :data:`ESTIMATORS`) starts from ``initial``'s k, b, gamma and an eps_0 that makes
    the first sample it gets lie on the model: eps_0 = gamma eps - ln(1 + F / k).

    Parameters
    ----------
    p : DlrJointParams
        The motor's J_m, b_m and the pulleys r_m, r_j.
    element : {"alpha", "beta"}
        The element and motor identified.
    method : str
        A key of :data:`ESTIMATORS`.
    initial : ElementEstimate
        Where k, b, gamma start (eps_0 is found as above).
    window : int
        Samples of the smoothing filter (odd, at least 3).
    dt : float
        The sample period [s].
    start, rho, loaded : float
        The estimator's (seconds of ``update``'s ``t`` before it learns, forgetting
        factor, least force [N]).
    """

    def __init__(self, p: DlrJointParams, element: str, method: str,
                 initial: ElementEstimate, window: int = 41, dt: float = 1e-3,
                 start: float = 1.0, rho: float = 0.9995, loaded: float = 0.5):
        self.p, self.index, self.dt = p, ("alpha", "beta").index(element), dt
        self.method, self.initial = ESTIMATORS[method], initial
        self.start, self.rho, self.loaded = start, rho, loaded
        self.weights, self.half = smoothing_kernel(window), window // 2
        self.lag = 2 * self.half + 1    # the sample taken is this many before the newest
        self.estimator = None
        self.reset()

    def reset(self) -> None:
        """Forget the samples in flight (a gap in the readings, outputs disabled); what
        was learnt stays."""
        self._readings: list[tuple[float, float, float, float]] = []
        self._centres: list[tuple[float, float, np.ndarray, np.ndarray]] = []

    @property
    def estimate(self) -> ElementEstimate | None:
        """The newest estimate; None before the first sample was taken."""
        return None if self.estimator is None else self.estimator.estimate

    def update(self, t: float, theta: float, angle: float, torque: float) -> bool:
        """One sample: time [s], joint and motor angle [rad] and the motor torque over
        the period that ends at this sample [N m]. True when the estimator took one."""
        p, h = self.p, self.half
        eps = compressions(theta, angle, angle, p)[self.index]
        self._readings.append((t, eps, angle, torque))
        if len(self._readings) < 2 * h + 3:
            return False
        t_r, eps_r, angle_r, torque_r = (np.array(c) for c in zip(*self._readings))
        del self._readings[0]
        mean = 0.5 * (torque_r[1:-1] + torque_r[2:])
        rate = (angle_r[2:] - angle_r[:-2]) / (2.0 * self.dt)
        acceleration = (angle_r[2:] - 2.0 * angle_r[1:-1] + angle_r[:-2]) / self.dt ** 2
        force = self.weights @ (mean - p.b_m * rate - p.J_m * acceleration) / p.r_m
        eps_rate = (eps_r[2:] - eps_r[:-2]) / (2.0 * self.dt)
        self._centres.append((t_r[h + 1], force, eps_r[1:-1], eps_rate))
        if len(self._centres) < 2 * h + 1:
            return False
        loaded = min(c[1] for c in self._centres) > self.loaded
        t_c, force, eps_w, rate_w = self._centres[h]
        del self._centres[0]
        if not loaded or t_c < self.start:
            return False
        if self.estimator is None:
            k, b, gamma = self.initial.k, self.initial.b, self.initial.gamma
            eps_0 = gamma * float(self.weights @ eps_w) - math.log1p(force / k)
            self.estimator = self.method(ElementEstimate(k, b, gamma, eps_0, float("nan")),
                                         rho=self.rho, start=self.start, loaded=self.loaded)
        self.estimator.update(t_c, force, eps_w, rate_w, self.weights)
        return True
