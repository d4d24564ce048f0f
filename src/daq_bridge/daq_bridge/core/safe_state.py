"""What the bridge writes when the outputs are not enabled: each device's safe state.

* ``zero``: zero on every actuator (the UB Hand: a tendon without motor torque goes slack
  and the hinge springs open the finger; the rig).
* ``dlr_pretension``: the DLR joint keeps its elements at the least pretension the
  controller would command, the slack-free floor S_T of eq. (5.11), so the joint neither
  snaps open nor stores more energy than it must: each motor holds the torque
  r_m F_pre with F_pre = S_T / (2 gamma r_j^2) (from S = 2 gamma r_j^2 (k + F) per
  element pair, eq. (5.8) at equal compressions). Both motor torques are then constant,
  so the joint settles where the two element forces balance. If an element is slack at
  the last measurement (compression <= 0, eq. (5.3)-(5.4)), both motors get zero
  instead: the motor of a slack element would run into it at full speed, and the other
  one, unopposed, would swing the joint to its end.
"""
from __future__ import annotations

import numpy as np

from ubhand_description.core.dlr_joint import DlrJointDescription, compressions

SAFE_STATES = ("zero", "dlr_pretension")


def pretension_torque(description: DlrJointDescription) -> float:
    """r_m F_pre [N m] of the ``dlr_pretension`` safe state."""
    p = description.params
    force = description.limits.stiffness_threshold / (2.0 * p.gamma * p.r_j ** 2)
    return p.r_m * force


def dlr_safe_torques(positions: dict[str, float] | None, description: DlrJointDescription
                     ) -> np.ndarray:
    """Safe torques [N m] of motors (alpha, beta), shape (2,), for the latest measured
    positions ``{theta, alpha, beta}`` [rad] (None: nothing measured yet, zero)."""
    if positions is None:
        return np.zeros(2)
    eps = compressions(positions["theta"], positions["alpha"], positions["beta"],
                       description.params)
    if min(eps) <= 0.0:
        return np.zeros(2)
    return np.full(2, pretension_torque(description))
