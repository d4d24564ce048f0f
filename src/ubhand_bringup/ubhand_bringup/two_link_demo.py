"""The two-link arms of chapters 4 and 6, simulated with the library's models and
controllers; a one-screen summary and the plots (``--out``, PNG).

Neither arm has a board, a channel map or a plant node in this project, so this demo
runs no ROS graph and records no bag: it integrates the models as the tests do.

* Chapter 4: the antagonistic two-link arm (four exponential elements) under its full
  feedback linearization (4.22)-(4.34): position sines on both joints while joint 1's
  stiffness swings 150 +- 40 N m/rad, every pole at -20 1/s.
* Chapter 6, the case study of 6.5: the arm of Table 6.1 under feedback linearization
  with the velocities filtered from the positions, K_p = K_v = 3, D = 8 and D = 1; a
  0.2 rad step on joint 2 at t = 0, -2 rad on joint 1 at 10 s. Run twice: with Table
  6.1's I about each link's centre of mass (as printed: both D settle) and about the
  joint axes (then I - m a_c^2 < 0: M(q) is indefinite, singular where det M = 0, and
  the arm diverges), the reading under which the thesis's figures of a diverging D = 1
  can arise.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

CASE_STUDY_STEP = 10.0          # [s]: the -2 rad step on joint 1
DIVERGED_SPEED = 100.0          # [rad/s]: a joint this fast has left the model's range


def _parse(argv):
    parser = argparse.ArgumentParser(prog="two_link_demo",
                                     description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--duration", type=float, default=25.0,
                        help="simulated seconds of the chapter 6 case study (default 25; "
                             "its second step comes at 10 s)")
    parser.add_argument("--out", default=None,
                        help="folder for the plots (default runs/two_link-<time>)")
    return parser.parse_args(argv)


def axis_reading(p):
    """Table 6.1 with each I read as the inertia about the link's joint axis: the
    centre-of-mass inertia is then I - m a_c^2 (negative for the table's values)."""
    return dataclasses.replace(p, I1=p.I1 - p.m1 * p.ac1 ** 2, I2=p.I2 - p.m2 * p.ac2 ** 2)


def singular_q2(p) -> float | None:
    """The smallest q_2 in (0, pi) [rad] where det M(q) = 0, or None (M definite)."""
    from scipy.optimize import brentq

    from ubhand_description.models.two_link import mass_matrix

    def det(q2):
        return float(np.linalg.det(mass_matrix(np.array([0.0, q2]), p)))

    grid = np.linspace(1e-3, math.pi - 1e-3, 721)
    values = [det(q) for q in grid]
    for a, b, fa, fb in zip(grid, grid[1:], values, values[1:]):
        if fa * fb <= 0.0:
            return brentq(det, a, b)
    return None


def case_study(p, d: float, seconds: float, dt: float = 2e-3) -> dict:
    """The 6.5 case study at filter bandwidth ``d`` [rad/s]: times [s], joint angles
    [rad] (steps, 2), and when the arm diverged [s] (None if it did not)."""
    from ubhand_control.core.filtered_velocity import FilteredFeedbackLinearization
    from ubhand_description.models.two_link import step

    controller = FilteredFeedbackLinearization([3.0, 3.0], [3.0, 3.0], [d, d], p)
    x = np.zeros(4)
    times, angles, diverged = [], [], None
    with np.errstate(all="ignore"):             # a diverging arm overflows: judged below
        for k in range(int(round(seconds / dt))):
            t = k * dt
            setpoint = np.array([-2.0 if t >= CASE_STUDY_STEP else 0.0, 0.2])
            torque = controller.update(x[:2], (setpoint, np.zeros(2), np.zeros(2)), dt)
            x = step(t, x, torque, dt, p, substeps=1)
            if not np.all(np.isfinite(x)) or np.max(np.abs(x[2:])) > DIVERGED_SPEED:
                diverged = t + dt
                break
            times.append(t + dt)
            angles.append(x[:2].copy())
    return {"t": np.array(times), "q": np.array(angles).reshape(-1, 2), "diverged": diverged}


def arm_tracking(seconds: float = 2.0) -> dict:
    """Chapter 4: the largest position error after the start-up transient [rad] and the
    largest error of joint 1's stiffness from its 150 +- 40 N m/rad sine [N m/rad]."""
    from scipy.integrate import solve_ivp

    from ubhand_control.core.antagonistic import ArmLinearization
    from ubhand_description.models import antagonistic_arm as arm

    p = arm.AntagonisticArmParams()
    controller = ArmLinearization(p, 20.0, 20.0)
    x0 = np.zeros(12)
    # Both elements of each joint preloaded to S = 150 N m/rad at theta = 0.
    x0[4:6] = x0[8:10] = math.log(150.0 / (2 * p.k * p.gamma * p.r_j ** 2)) / p.gamma / p.r_m

    def sine(amplitude, frequency, t, offset=0.0):
        w = 2 * math.pi * frequency
        return np.array([offset + amplitude * math.sin(w * t), amplitude * w * math.cos(w * t),
                         -amplitude * w ** 2 * math.sin(w * t),
                         -amplitude * w ** 3 * math.cos(w * t),
                         amplitude * w ** 4 * math.sin(w * t)])

    def references(t):
        theta_d = np.array([sine(0.3, 0.5, t), sine(0.2, 1.0, t)]).T
        stiffness_d = np.array([sine(40.0, 1.0, t, 150.0)[:3], [150.0, 0.0, 0.0]]).T
        return theta_d, stiffness_d

    times = np.linspace(0.0, seconds, 401)
    run = solve_ivp(lambda t, x: arm.f(t, x, controller.update(x, *references(t)), p),
                    (0.0, seconds), x0, t_eval=times, max_step=2e-3, rtol=1e-8, atol=1e-10)
    late = run.t >= 1.0                 # the start-up transient (poles at -20) gone
    theta_error = np.array([x[0:2] - references(t)[0][0] for t, x in zip(run.t, run.y.T)])
    stiffness = np.array([arm.joint_stiffness(x, p)[0] for x in run.y.T])
    stiffness_error = stiffness - [references(t)[1][0, 0] for t in run.t]
    return {"t": run.t, "theta_error": theta_error,
            "position_max": float(np.max(np.abs(theta_error[late]))),
            "stiffness_max": float(np.max(np.abs(stiffness_error[late])))}


def _outcome(run: dict, seconds: float) -> str:
    if run["diverged"] is not None:
        return f"diverged at t = {run['diverged']:.2f} s"
    target = np.array([-2.0 if seconds > CASE_STUDY_STEP else 0.0, 0.2])
    error = np.max(np.abs(run["q"][-1] - target))
    return f"final error {error:.2e} rad at t = {run['t'][-1]:.1f} s"


def _plots(out: Path, arm: dict, runs: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, squeeze=False)
    for row, reading in enumerate(("centre of mass", "joint axes")):
        for column, d in enumerate((8.0, 1.0)):
            run, ax = runs[reading, d], axes[row][column]
            for joint in range(2):
                ax.plot(run["t"], run["q"][:, joint], label=f"q{joint + 1}")
            ax.set_title(f"D = {d:g}, I about the {reading}", fontsize=9)
            ax.set_ylabel("rad")
            ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    figure.tight_layout()
    chapter6 = out / "chapter6_case_study.png"
    figure.savefig(chapter6, dpi=100)
    plt.close(figure)
    figure, ax = plt.subplots(figsize=(8, 3))
    for joint in range(2):
        ax.plot(arm["t"], arm["theta_error"][:, joint], label=f"theta{joint + 1} error")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rad")
    ax.set_title("chapter 4: antagonistic arm, feedback linearization", fontsize=9)
    ax.legend(fontsize=8)
    figure.tight_layout()
    chapter4 = out / "chapter4_tracking.png"
    figure.savefig(chapter4, dpi=100)
    plt.close(figure)
    return [chapter4, chapter6]


def main(argv=None) -> int:
    args = _parse(argv)
    if not args.duration > 0:
        print(f"error: --duration {args.duration}: must be positive (simulated seconds).",
              file=sys.stderr)
        return 2
    from ubhand_description.models.two_link import TwoLinkParams

    out = Path(args.out or f"runs/two_link-{time.strftime('%Y%m%d-%H%M%S')}")
    start = time.perf_counter()
    arm = arm_tracking()
    printed = TwoLinkParams()
    readings = {"centre of mass": printed, "joint axes": axis_reading(printed)}
    runs = {(name, d): case_study(p, d, args.duration)
            for name, p in readings.items() for d in (8.0, 1.0)}
    plots = _plots(out, arm, runs)
    singular = singular_q2(readings["joint axes"])
    lines = [f"two-link arms, simulated (no graph): {time.perf_counter() - start:.1f} s wall",
             f"  chapter 4   antagonistic arm, feedback linearization: position error "
             f"max {arm['position_max']:.1e} rad, joint 1 stiffness error max "
             f"{arm['stiffness_max']:.1e} N m/rad (after 1 s)",
             f"  chapter 6   case study, {args.duration:g} s (K_p = K_v = 3):"]
    for name in readings:
        for d in (8.0, 1.0):
            lines.append(f"    I about the {name:15s} D = {d:g}: {_outcome(runs[name, d], args.duration)}")
    where = (f"M(q) singular at q2 = {singular:.3f} rad" if singular is not None
             else "M(q) definite")
    lines.append(f"    I about the joint axes: centre-of-mass inertia I - m a_c^2 = "
                 f"{readings['joint axes'].I1:.2e} kg m^2 < 0, {where}")
    lines.append(f"  plots       {', '.join(str(p) for p in plots)}")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
