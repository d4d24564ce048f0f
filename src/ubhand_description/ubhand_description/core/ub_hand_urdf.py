"""A URDF of the hand, generated from the same description the plant and the kinematics
task load (one source of truth).

Each Denavit-Hartenberg joint i becomes a revolute URDF joint about its own z axis placed
at frame i-1; the fixed part of its row, Rz(theta) Tz(d) Tx(a) Rx(alpha), becomes the
origin of the next joint (or of the fixed ``<finger>_tip`` joint), so the URDF's forward
kinematics is the description's. Locked joints are ``fixed``; coupled joints ``mimic``
the joint they follow. Effort limits are the tendon force times the hinge's r (a bound
on the torque one tendon applies), velocity limits the motor's no-load speed over r.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .dlr_joint import load_dlr_joint
from .dlr_joint_urdf import dlr_joint_urdf
from .ub_hand import HandDescription, dh_transform, load_hand
from .validation import ConfigError


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix (inverse of ``rpy_matrix``)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0     # gimbal lock: fold yaw into roll


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(f"{v:.9g}" for v in T[:3, 3])
    rpy = " ".join(f"{v:.9g}" for v in matrix_to_rpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def hand_urdf(hand: HandDescription) -> str:
    """The URDF text of ``hand``."""
    palm = f"{hand.name}_palm"
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(hand.name)}>",
             f"  <link name={quoteattr(palm)}/>"]
    force = hand.actuation["tendon_force_max"]
    speed = hand.actuation["motor_no_load_speed"]
    arms = {}
    for tendon in hand.tendons:
        for joint, _ in tendon.weights:
            arms[joint] = max(arms.get(joint, 0.0), tendon.r)
    for finger in hand.fingers:
        parent = f"{finger.name}_base_link"
        lines += [f"  <link name={quoteattr(parent)}/>",
                  f"  <joint name={quoteattr(finger.name + '_base')} type=\"fixed\">",
                  f"    <parent link={quoteattr(palm)}/><child link={quoteattr(parent)}/>",
                  f"    {_origin(finger.base)}", "  </joint>"]
        origin = np.eye(4)
        for joint in finger.joints:
            child = f"{joint.name}_link"
            kind = "fixed" if joint.mobility == "L" else "revolute"
            lines += [f"  <link name={quoteattr(child)}/>",
                      f"  <joint name={quoteattr(joint.name)} type=\"{kind}\">",
                      f"    <parent link={quoteattr(parent)}/><child link={quoteattr(child)}/>",
                      f"    {_origin(origin)}"]
            if kind == "revolute":
                arm = arms.get(joint.name) or arms.get(joint.coupled_to, 0.0)
                lines += ['    <axis xyz="0 0 1"/>',
                          f'    <limit lower="{joint.lower:.9g}" upper="{joint.upper:.9g}" '
                          f'effort="{force * arm:.6g}" velocity="{speed / arm:.6g}"/>']
            if joint.mobility == "C":
                lines.append(f"    <mimic joint={quoteattr(joint.coupled_to)} "
                             f"multiplier=\"{joint.ratio:.9g}\" offset=\"0\"/>")
            lines.append("  </joint>")
            a, alpha, d, theta = joint.dh
            origin = dh_transform(a, alpha, d, theta)
            parent = child
        tip = f"{finger.name}_tip"
        lines += [f"  <link name={quoteattr(tip)}/>",
                  f"  <joint name={quoteattr(tip + '_joint')} type=\"fixed\">",
                  f"    <parent link={quoteattr(parent)}/><child link={quoteattr(tip)}/>",
                  f"    {_origin(origin)}", "  </joint>"]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """``ubhand_urdf [--device ub_hand|dlr_joint] [--description FILE] [--prefix P]
    [--output FILE]``."""
    parser = argparse.ArgumentParser(prog="ubhand_urdf",
                                     description="The URDF of the UB Hand or the DLR joint, "
                                                 "generated from its description.")
    parser.add_argument("--device", choices=("ub_hand", "dlr_joint"), default="ub_hand")
    parser.add_argument("--description", help="device description YAML (default: packaged)")
    parser.add_argument("--prefix", default="", help="ub_hand: prefix of every name")
    parser.add_argument("--output", help="write here instead of standard output")
    args = parser.parse_args(argv)
    try:
        if args.device == "dlr_joint":
            text = dlr_joint_urdf(load_dlr_joint(args.description))
        else:
            text = hand_urdf(load_hand(args.description, args.prefix))
    except ConfigError as error:
        print(f"ubhand_urdf: {error}", file=sys.stderr)
        return 2
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
