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

from ..core.jit import njit

# Effect codes, shared with :mod:`.effects`.
FORCE_CODES = {"coulomb_friction": 1, "stiction": 2, "dahl_friction": 3,
               "viscous_friction": 4, "offset": 5}
SENSOR_CODES = {"quantization": 1, "backlash": 2}
INPUT_CODES = {"saturation": 1, "time_delay": 2}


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
    if code == 5:
        return theta[0]
    return 0.0


@njit(cache=True)
def _stage(rhs, x, u, q, tau, code, joint, velocity, theta, memory, v):
    if code > 0:
        tau[joint] = _force(code, theta, x[velocity], memory, v)
    return rhs(x, u, tau, q)


@njit(cache=True)
def _input(code, theta, commands, i, h):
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


@njit(cache=True)
def run(rhs, outputs, x0, u, starts, steps, h, substeps, q, n_joints, force_code, joint, position,
        velocity, force_theta, v, sensor_code, sensor_column, sensor_theta, y0, simulated,
        pid, reference, pid_input, pid_measured, input_code, input_theta):
    """Fill ``simulated`` (m, n_outputs), prefilled with the measurement, segment by
    segment, each sample step in ``substeps`` RK4 steps; ``v`` holds the force law's constants (:mod:`.effects`), ``pid`` is [kp, ki, kd, derivative on measurement (1) or error (0), u_min,
    u_max], empty for no controller."""
    m = u.shape[0]
    dt = h / substeps
    tau = np.zeros(n_joints)
    for b in range(x0.shape[0]):
        x = x0[b].copy()
        memory = 0.0
        if force_code == 3:
            memory = force_theta[0] * math.tanh(
                x[velocity] / max(v[0], force_theta[0] * v[1]))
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
                u_now[pid_input] = _input(input_code, input_theta, commands, i, h)
            for _ in range(substeps):
                tau[:] = 0.0
                k1 = _stage(rhs, x, u_now, q, tau, force_code, joint, velocity, force_theta,
                            memory, v)
                k2 = _stage(rhs, x + 0.5 * dt * k1, u_now, q, tau, force_code, joint,
                            velocity, force_theta, memory, v)
                k3 = _stage(rhs, x + 0.5 * dt * k2, u_now, q, tau, force_code, joint,
                            velocity, force_theta, memory, v)
                k4 = _stage(rhs, x + dt * k3, u_now, q, tau, force_code, joint, velocity,
                            force_theta, memory, v)
                x_next = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                if force_code == 3:
                    dq = x_next[position] - x[position]
                    if dq != 0.0:
                        direction = 1.0 if dq > 0.0 else -1.0
                        target = direction * force_theta[0]
                        memory = target + (memory - target) * math.exp(-abs(dq)
                                                                       / force_theta[1])
                x = x_next
            reading = outputs(x, q)
            if sensor_code == 1:
                step = sensor_theta[0]
                reading[sensor_column] = step * math.floor(reading[sensor_column] / step + 0.5)
            elif sensor_code == 2:
                half = 0.5 * sensor_theta[0]
                sensor_memory = min(max(sensor_memory, reading[sensor_column] - half),
                                    reading[sensor_column] + half)
                reading[sensor_column] = sensor_memory
            simulated[i + 1] = reading
    return simulated
