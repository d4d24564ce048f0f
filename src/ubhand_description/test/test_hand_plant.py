"""The UB Hand 3 plant: statics of eq. (2.5), coupled and locked joints, the pad contact,
and the compiled model against the same code run by the Python interpreter."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ubhand_description.models import hand
from ubhand_description.core.ub_hand import chain_tip, load_hand, moment_arm

DESCRIPTION = load_hand()
PARAMS = hand.hand_params(DESCRIPTION)
T, J = PARAMS.n_tendons, PARAMS.n_joints
RADIUS = DESCRIPTION.actuation["pulley_radius"]


def _settle(params, tensions, seconds, x=None):
    """Hold motor torques for ``tensions`` [N] (shape (T,)) for ``seconds``."""
    u = np.zeros(T + 3 * params.n_fingers)
    u[:T] = RADIUS * np.asarray(tensions)
    x = hand.rest_state(params) if x is None else x
    for _ in range(int(round(seconds / 1e-3))):
        x = hand.advance(x, u, params, 1e-3)
    return x


def _outputs(x, params=PARAMS):
    return dict(zip(hand.output_names(params), hand.output(x, params)))


def test_coupled_joints_follow_their_medial_joint_and_locked_ones_stay_put():
    y = _outputs(_settle(PARAMS, np.full(T, 10.0), 0.6))
    for joint in DESCRIPTION.joints:
        if joint.mobility == "C":
            assert y[joint.name] == pytest.approx(joint.ratio * y[joint.coupled_to], abs=1e-12)
            assert y[joint.name] > 0.2
        if joint.mobility == "L":
            assert y[joint.name] == 0.0


def test_a_pulled_hinge_settles_where_its_spring_balances_the_tendon_eq_2_5():
    medial = DESCRIPTION.actuator_names.index("index_medial_tendon")
    tensions = np.zeros(T)
    tensions[medial] = 8.0
    y = _outputs(_settle(PARAMS, tensions, 1.5))
    q = y["index_medial"]
    tendon = DESCRIPTION.tendons[medial]
    arm = moment_arm(q, tendon.r, tendon.d, tendon.theta0)
    joint = [j for j in DESCRIPTION.joints if j.name == "index_medial"][0]
    assert joint.stiffness * q == pytest.approx(arm * y["index_medial_tendon_joint_tension"],
                                                rel=2e-3)
    # The sheath holds back at most the Capstan share exp(-mu gamma) of eq. (3.7).
    nu = DESCRIPTION.tendon["friction"] * tendon.sheath_angle
    ratio = y["index_medial_tendon_joint_tension"] / y["index_medial_tendon_tension"]
    assert np.exp(-nu) - 1e-3 <= ratio <= 1.0


def test_the_pad_stops_the_fingertip_on_the_object_with_k_c_times_the_depth():
    # A rod across the path of the index fingertip: pulled at 10 N per tendon, the free
    # tip passes (0.129, 0.069) and stops near (0.100, 0.070) m.
    contact = hand.Contact(point=(0.115, 0.0, 0.072), axis=(0.0, 1.0, 0.0), radius=0.015,
                           stiffness=2000.0, damping=5.0)
    params = hand.hand_params(DESCRIPTION, contact)
    index = [DESCRIPTION.actuator_names.index(f"index_{j}_tendon")
             for j in ("proximal", "medial", "distal")]
    tensions = np.zeros(T)
    tensions[index] = 10.0
    x = _settle(params, tensions, 1.5)
    free = _settle(PARAMS, tensions, 1.5)
    q = hand.joint_positions(x, params)
    finger = DESCRIPTION.finger("index")
    rows = DESCRIPTION.finger_rows(finger)
    C_f = DESCRIPTION.coupling[rows]
    tip, jacobian = chain_tip(C_f @ q, finger.dh, finger.base)
    radial = tip - np.array(contact.point)
    radial[1] = 0.0
    depth = contact.radius - np.linalg.norm(radial)
    assert 1e-4 < depth < 5e-3                                  # pressed, not through
    assert not np.allclose(q, hand.joint_positions(free, PARAMS), atol=0.05)
    # Statics of every index joint: tendon torque - spring + J^T (k_c depth n) = 0.
    y = _outputs(x, params)
    pulled = np.array([y[f"{DESCRIPTION.actuator_names[i]}_joint_tension"] for i in index])
    cols = [DESCRIPTION.independent_names.index(f"index_{j}")
            for j in ("proximal", "medial", "distal")]
    tendons = [DESCRIPTION.tendons[i] for i in index]
    arms = np.array([moment_arm(q[c], t.r, t.d, t.theta0) for c, t in zip(cols, tendons)])
    stiffness = np.array([j.stiffness for j in finger.joints[1:]])
    pad = (jacobian @ C_f).T @ (contact.stiffness * depth * radial / np.linalg.norm(radial))
    balance = arms * pulled - stiffness * q[cols] + pad[cols]
    assert np.max(np.abs(pad[cols])) > 0.2 * np.max(arms * pulled)   # the pad matters
    assert np.max(np.abs(balance)) < 0.01 * np.max(arms * pulled)


def test_compiled_plant_gives_the_numbers_of_the_interpreted_one(tmp_path):
    contact = hand.Contact(point=(0.13, 0.0, 0.06), axis=(0.0, 1.0, 0.0), radius=0.03)
    params = hand.hand_params(DESCRIPTION, contact)
    rng = np.random.default_rng(7)
    torques = RADIUS * rng.uniform(0.0, 20.0, T)
    tip_force = rng.normal(0.0, 0.2, 3 * params.n_fingers)
    script = tmp_path / "run.py"
    script.write_text(f"""
import json, numpy as np
from ubhand_description.models import hand
from ubhand_description.core.ub_hand import load_hand
p = hand.hand_params(load_hand(), hand.Contact(point=(0.13, 0.0, 0.06), axis=(0.0, 1.0, 0.0),
                                               radius=0.03))
u = np.array({list(np.r_[torques, tip_force])})
x = hand.rest_state(p)
for _ in range(5):
    x = hand.advance(x, u, p, 1e-3)
print(json.dumps(x.tolist()))
""")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    run = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True,
                         timeout=300, check=True)
    interpreted = np.array(json.loads(run.stdout))
    x = hand.rest_state(params)
    for _ in range(5):
        x = hand.advance(x, np.r_[torques, tip_force], params, 1e-3)
    assert np.any(x != 0.0)
    assert np.allclose(x, interpreted, rtol=1e-9, atol=1e-12)
