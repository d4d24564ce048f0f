"""Kinematics task of the UB Hand: tendon maps, fingertip kinematics, the thumb's
workspace, the impedance law measured on the plant, several hands at once."""
import numpy as np
import pytest
import yaml

from ubhand_description.models import hand as plant
from ubhand_control.core.hand_kinematics import HandKinematics, HandModel
from ubhand_description.core.ub_hand import default_hand_file, load_hand

DESCRIPTION = load_hand()
MODEL = HandModel(DESCRIPTION)
LOWER, UPPER = DESCRIPTION.independent_range()
RNG = np.random.default_rng(11)


def _random_q():
    return RNG.uniform(LOWER + 0.05 * (UPPER - LOWER), UPPER - 0.05 * (UPPER - LOWER))


def test_motor_setpoints_and_the_joint_estimate_are_inverse():
    for _ in range(20):
        q = _random_q()
        setpoint = MODEL.tendon_setpoint(q)
        estimate = MODEL.joints_from_motors(setpoint.angle, setpoint.tension)
        assert np.allclose(estimate, q, atol=1e-9)


@pytest.mark.parametrize("finger", MODEL.finger_names)
def test_fingertip_jacobian_matches_finite_differences(finger):
    q = _random_q()
    _, jacobian = MODEL.fingertip(finger, q)
    step = 1e-7
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = step
        numeric = (MODEL.fingertip(finger, q + dq)[0] - MODEL.fingertip(finger, q - dq)[0]) / (
            2 * step)
        assert np.allclose(jacobian[:, j], numeric, atol=1e-8)
    outside = np.setdiff1d(np.arange(len(q)), MODEL.finger_joints(finger))
    assert np.all(jacobian[:, outside] == 0.0)


@pytest.mark.parametrize("finger", MODEL.finger_names)
def test_inverse_kinematics_reaches_what_forward_kinematics_gives(finger):
    for _ in range(5):
        q = _random_q()
        target, _ = MODEL.fingertip(finger, q)
        solution, miss = MODEL.inverse_kinematics(finger, target, np.zeros_like(q))
        assert miss < 1e-6
        assert np.allclose(MODEL.fingertip(finger, solution)[0], target, atol=1e-6)
        cols = MODEL.finger_joints(finger)
        assert np.all(solution[cols] >= LOWER[cols]) and np.all(solution[cols] <= UPPER[cols])


def test_inverse_kinematics_finishes_near_the_straight_singular_posture():
    """A case met along config/ub_hand_fingertip.yaml: the thumb almost straight (its
    chain singular, flexion on its lower bound), where 30 damped steps alone stop 0.13 mm
    short; the bounded least-squares finish must reach the target (within the 5 um that
    rounding the target to the micrometre puts it beyond the range's end)."""
    q0 = np.zeros(len(LOWER))
    q0[[MODEL.joint_names.index(n) for n in ("thumb_rotation", "thumb_flexion",
                                              "thumb_medial")]] = 0.000414, 0.001207, 4.4e-05
    target = np.array([0.080322, 0.110956, 0.010183])
    solution, miss = MODEL.inverse_kinematics("thumb", target, q0)
    assert miss < 1e-5
    assert np.allclose(MODEL.fingertip("thumb", solution)[0], target, atol=1e-5)


def test_the_thumb_s_three_tendons_reach_its_two_dof_workspace():
    """Every point of the hinge's range is held by pulling tendons only, within 70 N,
    with the torques the springs need (eq. (2.5), (2.7))."""
    limit = DESCRIPTION.actuation["tendon_force_max"]
    rotation = MODEL.joint_names.index("thumb_rotation")
    flexion = MODEL.joint_names.index("thumb_flexion")
    hinge_tendons = [MODEL.actuator_names.index(f"thumb_t{i}_tendon") for i in (1, 2, 3)]
    for a in np.linspace(LOWER[rotation], UPPER[rotation], 11):
        for b in np.linspace(LOWER[flexion], UPPER[flexion], 11):
            q = np.zeros(len(LOWER))
            q[[rotation, flexion]] = a, b
            f = MODEL.holding_tensions(q)
            assert np.all(f[hinge_tendons] >= MODEL.pretension - 1e-9)
            assert np.all(f[hinge_tendons] <= limit)
            tau = MODEL.joint_torques(q, f)
            assert tau[[rotation, flexion]] == pytest.approx(
                MODEL.hinge_stiffness[[rotation, flexion]] * q[[rotation, flexion]], abs=1e-12)


def _frictionless(tmp_path):
    data = yaml.safe_load(default_hand_file().read_text())
    data["tendon"]["friction"] = 0.0
    path = tmp_path / "frictionless.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_hand(path)


def test_impedance_law_gives_the_commanded_fingertip_stiffness(tmp_path):
    """Eq. (2.3)-(2.7) closed through the plant at 4 ms: push the index fingertip with
    0.1 N along each axis and read the stiffness off the displacements. The sheath's
    friction is off: with it, the tendons stick and the law no longer sets the tension
    at the joint (see the issue note)."""
    description = _frictionless(tmp_path)
    model = HandModel(description, pretension=0.5)
    params = plant.hand_params(description)
    T, radius = params.n_tendons, description.actuation["pulley_radius"]
    tip = 3 * [f.name for f in description.fingers].index("index")
    posture = np.zeros(params.n_joints)
    for name, value in (("index_yaw", 0.15), ("index_proximal", 0.6), ("index_medial", 0.6),
                        ("index_distal", 0.5)):
        posture[model.joint_names.index(name)] = value
    target, _ = model.fingertip("index", posture)
    stiffness = 30.0

    def settle(x, force, seconds):
        u = np.zeros(T + 3 * params.n_fingers)
        u[T + tip:T + tip + 3] = force
        for _ in range(int(seconds / 0.004)):
            y = plant.output(x, params)
            q = model.joints_from_motors(y[:T], y[T:2 * T])
            tau = model.impedance_torques(q, np.zeros_like(q), {"index": target},
                                          stiffness * np.eye(3), np.zeros((3, 3)), posture, 0.05)
            u[:T] = radius * model.static_tensions(q, tau)[0]
            for _ in range(4):
                x = plant.advance(x, u, params, 1e-3)
        return x

    def tip_position(x):
        return model.fingertip("index", plant.joint_positions(x, params))[0]

    rest = settle(plant.rest_state(params), np.zeros(3), 1.5)
    p0 = tip_position(rest)
    assert np.linalg.norm(p0 - target) < 1e-3
    push = 0.1
    displacements = np.column_stack([tip_position(settle(rest, push * axis, 0.8)) - p0
                                     for axis in np.eye(3)])
    measured = push * np.linalg.inv(displacements)
    assert np.allclose(measured, stiffness * np.eye(3), atol=0.1 * stiffness)


def test_two_hands_of_different_sizes_in_one_task(tmp_path):
    data = yaml.safe_load(default_hand_file().read_text())
    for finger in data["fingers"].values():
        for joint in finger["joints"].values():
            joint["dh"][0] *= 0.8                      # a smaller hand
    small_file = tmp_path / "small.yaml"
    small_file.write_text(yaml.safe_dump(data, sort_keys=False))
    task = HandKinematics([load_hand(prefix="right_"), load_hand(small_file, prefix="left_")])
    right, left = task.hands
    assert len(task.actuator_names) == 32 and len(set(task.joint_names)) == 30
    q = _random_q()
    for finger in ("index", "thumb"):
        big = right.fingertip(f"right_{finger}", q)[0]
        small = left.fingertip(f"left_{finger}", q)[0]
        base = DESCRIPTION.finger(finger).base[:3, 3]
        assert np.allclose(small - base, 0.8 * (big - base), atol=1e-12)
    with pytest.raises(ValueError, match="prefix"):
        HandKinematics([load_hand(), load_hand()])
