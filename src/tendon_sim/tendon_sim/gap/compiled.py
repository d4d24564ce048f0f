"""The replay loop of :mod:`.replay`, compiled, for the built-in models.

Same integration, same effects, same controller as the Python loop (a test holds the two
together); the model enters as its compiled right-hand side with generalized forces at
its joints, ``rhs(x, u, tau, q)``, and its output map ``outputs(x, q)``, which are the
functions the plant node integrates. A diagnosis replays a recording thousands of times
(a grid and a least-squares fit per candidate), which a Python loop over 1 kHz samples
cannot afford.
"""
from __future__ import annotations

import math

import numpy as np

from ubhand_description.models.jit import njit

# The functions that take a model's compiled functions as arguments are not cached:
# numba keys such an entry by the argument dispatchers' per-process identities, so the
# cache never hits in a new process, grows by an entry each run, and its index breaks
# when a stale entry's dispatcher is gone (numba issues #2956, #6284).

# Effect codes, shared with :mod:`.effects`.
FORCE_CODES = {"coulomb_friction": 1, "stiction": 2, "dahl_friction": 3,
               "viscous_friction": 4}     # an offset is the constant ``bias``
SENSOR_CODES = {"quantization": 1, "backlash": 2}
INPUT_CODES = {"saturation": 1, "time_delay": 2}


@njit
def rows(rhs, x, u, q, n_joints):
    """``rhs`` over a batch with no generalized force, x (B, n), u (B, m) -> (B, n): a
    built-in model's ``f`` for the Python loop."""
    dx = np.empty_like(x)
    tau = np.zeros(n_joints)
    for row in range(x.shape[0]):
        dx[row] = rhs(x[row], u[row], tau, q)
    return dx


@njit
def output_rows(outputs, x, q, n_outputs):
    """``outputs`` over a batch, x (B, n) -> (B, n_outputs)."""
    y = np.empty((x.shape[0], n_outputs))
    for row in range(x.shape[0]):
        y[row] = outputs(x[row], q)
    return y


@njit(cache=True)
def _force(code, theta, qd, memory, constants):
    v, step_per_inertia = constants[0], constants[1]
    if code == 1:
        return -theta[0] * math.tanh(qd / max(v, theta[0] * step_per_inertia))
    if code == 2:
        f_c, f_s, v_s = theta[0], theta[1], theta[2]
        width = max(v, max(f_c, f_s) * step_per_inertia)
        return -(f_c + (f_s - f_c) * math.exp(-(qd / v_s) ** 2)) * math.tanh(qd / width)
    if code == 3:
        return -memory
    if code == 4:
        return -theta[0] * qd
    return 0.0


@njit(cache=True)
def _dahl(force, dq, theta):
    """Dahl's friction state after a travel dq: the exact solution of
    dF/dq = (sgn(dq) F_c - F) / z_0."""
    if dq == 0.0:
        return force
    target = theta[0] if dq > 0.0 else -theta[0]
    return target + (force - target) * math.exp(-abs(dq) / theta[1])


@njit(cache=True)
def dahl_history(positions, f_c, presliding):
    """Dahl's friction state along a measured position series, from rest at its start,
    shape (m,): what a segment that starts mid-record starts from."""
    theta = np.array([f_c, presliding])
    out = np.empty(positions.shape[0])
    force = 0.0
    out[0] = 0.0
    for i in range(1, positions.shape[0]):
        force = _dahl(force, positions[i] - positions[i - 1], theta)
        out[i] = force
    return out


@njit
def _stage(rhs, x, u, q, tau, bias, code, joint, velocity, theta, memory, v):
    tau[:] = bias
    if code > 0:
        tau[joint] += _force(code, theta, x[velocity], memory, v)
    return rhs(x, u, tau, q)


@njit(cache=True)
def loop_input(code, theta, commands, i, h):
    """The input effect ``code`` (1 saturation, 2 delay) on the loop's ``commands`` at
    sample ``i`` (the commands up to ``i`` given), step ``h`` [s]."""
    if code == 1:
        return min(max(commands[i], -theta[0]), theta[0])
    if code == 2:
        back = i - theta[0] / h
        if back <= 0.0:
            return commands[0]
        k = int(math.floor(back))
        frac = back - k
        return commands[k] * (1.0 - frac) + commands[min(k + 1, i)] * frac
    return commands[i]


@njit
def run(rhs, outputs, x0, u, starts, steps, h, substeps, q, n_joints, bias, force_code, joint,
        position, velocity, force_theta, v, memory0, sensor_code, sensor_column, sensor_theta, y0,
        simulated, pid, reference, pid_input, pid_measured, input_code, input_theta,
        commanded):
    """Fill ``simulated`` (m, n_outputs), prefilled with the measurement, segment by
    segment, each sample step in ``substeps`` RK4 steps; ``bias`` (n_joints,) is a
    constant generalized force at each joint (offsets), added to the force law's at
    ``joint``; ``v`` holds the force law's
    constants (:mod:`.effects`), ``memory0`` its memory at each segment's start (empty
    for none), ``pid`` is [kp, ki, kd, derivative on measurement (1) or error (0), u_min,
    u_max], empty for no controller; ``commanded`` (m,), unless empty, gets the command
    the controller gave at each sample it drove."""
    m = u.shape[0]
    tau = np.zeros(n_joints)
    for b in range(x0.shape[0]):
        x = x0[b].copy()
        memory = memory0[b] if memory0.size > 0 else 0.0
        reading = y0[b].copy()
        sensor_memory = reading[sensor_column] if sensor_code > 0 else 0.0
        integral = 0.0
        previous = 0.0
        commands = np.zeros(m if pid.size > 0 else 1)
        for j in range(steps):
            i = starts[b] + j
            if i + 1 >= m:
                break
            u_now = u[i].copy()
            if pid.size > 0:
                measured = reading[pid_measured]
                error = reference[i] - measured
                signal = -measured if pid[3] > 0.5 else error
                rate = 0.0 if j == 0 else (signal - previous) / h
                previous = signal
                unclipped = pid[0] * error + pid[1] * (integral + error * h) + pid[2] * rate
                command = min(max(unclipped, pid[4]), pid[5])
                if command == unclipped:
                    integral += error * h
                commands[i] = command
                if commanded.size > 0:
                    commanded[i] = command
                u_now[pid_input] = loop_input(input_code, input_theta, commands, i, h)
            x, memory = advance(rhs, x, u_now, h, substeps, q, tau, bias, force_code, joint,
                                position, velocity, force_theta, v, memory)
            reading = outputs(x, q)
            sensor_memory = sense(sensor_code, sensor_theta, reading, sensor_column,
                                  sensor_memory)
            simulated[i + 1] = reading
    return simulated


@njit
def advance(rhs, x, u_now, h, substeps, q, tau, bias, force_code, joint, position, velocity,
            force_theta, v, memory):
    """The state ``x`` (n,) and the force law's memory one sample step ``h`` on, in
    ``substeps`` RK4 steps with ``u_now`` held (:func:`run` has the arguments)."""
    dt = h / substeps
    for _ in range(substeps):
        # Dahl's force over the step: its value half a step of travel ahead.
        held = memory
        if force_code == 3:
            held = _dahl(memory, 0.5 * dt * x[velocity], force_theta)
        k1 = _stage(rhs, x, u_now, q, tau, bias, force_code, joint,
                    velocity, force_theta, held, v)
        k2 = _stage(rhs, x + 0.5 * dt * k1, u_now, q, tau, bias, force_code,
                    joint, velocity, force_theta, held, v)
        k3 = _stage(rhs, x + 0.5 * dt * k2, u_now, q, tau, bias, force_code,
                    joint, velocity, force_theta, held, v)
        k4 = _stage(rhs, x + dt * k3, u_now, q, tau, bias, force_code, joint,
                    velocity, force_theta, held, v)
        x_next = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if force_code == 3:
            memory = _dahl(memory, x_next[position] - x[position], force_theta)
        x = x_next
    return x, memory


@njit(cache=True)
def sense(code, theta, reading, column, memory):
    """The sensor effect on ``reading[column]``, in place: a quantizer (1) or a play (2,
    whose ``memory`` is returned)."""
    if code == 1:
        step = theta[0]
        reading[column] = step * math.floor(reading[column] / step + 0.5)
    elif code == 2:
        half = 0.5 * theta[0]
        memory = min(max(memory, reading[column] - half), reading[column] + half)
        reading[column] = memory
    return memory


_STEPPERS: dict = {}


def stepper(rhs, outputs):
    """A compiled sample step of the plant ``rhs`` / ``outputs`` for a loop driven from
    Python (one call a sample): ``step(x, u_now, h, substeps, q, tau, bias, force_code,
    joint, position, velocity, force_theta, v, memory, sensor_code, sensor_theta,
    sensor_column, sensor_memory) -> (x, memory, reading, sensor_memory)``
    (:func:`advance`, then :func:`sense` on the outputs). The model's functions are
    compiled into it: passed from Python on every call, numba would type them anew each
    time, which cost more than the step."""
    key = (rhs, outputs)
    if key not in _STEPPERS:
        @njit
        def step(x, u_now, h, substeps, q, tau, bias, force_code, joint, position, velocity,
                 force_theta, v, memory, sensor_code, sensor_theta, sensor_column,
                 sensor_memory):
            x, memory = advance(rhs, x, u_now, h, substeps, q, tau, bias, force_code, joint,
                                position, velocity, force_theta, v, memory)
            reading = outputs(x, q)
            sensor_memory = sense(sensor_code, sensor_theta, reading, sensor_column,
                                  sensor_memory)
            return x, memory, reading, sensor_memory

        _STEPPERS[key] = step
    return _STEPPERS[key]
