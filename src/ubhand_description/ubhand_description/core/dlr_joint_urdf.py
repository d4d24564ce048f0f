"""A URDF of the DLR antagonistic joint, from the same description the plant and the
controllers load (one source of truth).

The joint ``theta`` turns the link about the base's z axis within +-theta_max; the link
is drawn as a box of length l along its x axis. The two motors ``alpha`` and ``beta``
are ``continuous`` joints of their rotors: the description has no placement for them,
so their frames sit at the base (their angles still reach ``joint_states`` and TF). The
effort limit of ``theta`` is the largest joint torque one motor can hold through its
element, motor_torque_max r_j / r_m; the description has no speed limit, and URDF's
required ``velocity`` attribute is written as 0 (unknown; ros2_control's joint limits
take the speed from their own file).
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

from .dlr_joint import DlrJointDescription

JOINT_NAMES = ("theta", "alpha", "beta")
"""The URDF's joints: the link angle and the two motor angles, as ``motor_states``
names them."""


def dlr_joint_urdf(joint: DlrJointDescription, name: str = "dlr_joint") -> str:
    """The URDF text of ``joint``; its links are ``<name>_base``, ``<name>_link`` and
    ``<name>_rotor_alpha``/``_beta``."""
    p, limits = joint.params, joint.limits
    base, link = f"{name}_base", f"{name}_link"
    length, width = p.l, 0.1 * p.l
    effort = limits.motor_torque_max * p.r_j / p.r_m
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(name)}>",
             f"  <link name={quoteattr(base)}/>",
             f"  <link name={quoteattr(link)}>",
             "    <visual>",
             f'      <origin xyz="{length / 2:.9g} 0 0" rpy="0 0 0"/>',
             f'      <geometry><box size="{length:.9g} {width:.9g} {width:.9g}"/></geometry>',
             "    </visual>",
             "  </link>",
             '  <joint name="theta" type="revolute">',
             f"    <parent link={quoteattr(base)}/><child link={quoteattr(link)}/>",
             '    <origin xyz="0 0 0" rpy="0 0 0"/>',
             '    <axis xyz="0 0 1"/>',
             f'    <limit lower="{-limits.theta_max:.9g}" upper="{limits.theta_max:.9g}" '
             f'effort="{effort:.6g}" velocity="0"/>',
             "  </joint>"]
    for motor in JOINT_NAMES[1:]:
        rotor = f"{name}_rotor_{motor}"
        lines += [f"  <link name={quoteattr(rotor)}/>",
                  f'  <joint name="{motor}" type="continuous">',
                  f"    <parent link={quoteattr(base)}/><child link={quoteattr(rotor)}/>",
                  '    <origin xyz="0 0 0" rpy="0 0 0"/>',
                  '    <axis xyz="0 0 1"/>',
                  f'    <limit effort="{limits.motor_torque_max:.6g}" velocity="0"/>',
                  "  </joint>"]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
