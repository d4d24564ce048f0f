"""The UB Hand 3 description: Table 2.1, eq. (2.1)/(2.2), validation, and its URDF."""
import math

import numpy as np
import pytest
import yaml
from urdf_parser_py.urdf import URDF

from ubhand_description.core.ub_hand import (chain_tip, default_hand_file, load_hand,
                                             moment_arm, rpy_matrix, tendon_bending_angle,
                                             tendon_displacement)
from ubhand_description.core.ub_hand_urdf import hand_urdf, main as urdf_main
from ubhand_description.core.validation import ConfigError

# Table 2.1 of the thesis: finger -> (yaw, proximal, medial, distal); the thumb's
# 2-d.o.f. hinge "A^3" takes the yaw and proximal places.
TABLE_2_1 = {"index": ("A", "A", "A", "A"), "middle": ("L", "A", "A", "A"),
             "ring": ("L", "A", "A", "C"), "little": ("A", "A", "A", "C"),
             "thumb": ("A3", "A3", "A", "C")}
QUARTER = np.linspace(0.0, math.pi / 2, 91)


def test_mobility_is_table_2_1_with_20_joints_and_16_tendons():
    hand = load_hand()
    assert {f.name: tuple(j.mobility for j in f.joints) for f in hand.fingers} == TABLE_2_1
    assert len(hand.joints) == 20 and len(hand.actuator_names) == 16
    thumb = hand.finger("thumb")
    hinge = [t for t in thumb.tendons if len(t.weights) == 2]
    assert len(hinge) == 3                                    # A^3: three tendons
    for joint in hand.joints:
        if joint.mobility == "C":
            assert joint.coupled_to == f"{joint.finger}_medial"


def test_eq_2_2_inverts_eq_2_1_over_the_joint_range():
    hand = load_hand()
    for tendon in hand.tendons:
        geometry = (tendon.r, tendon.d, tendon.theta0, tendon.h0)
        h = tendon_displacement(QUARTER, *geometry)
        assert np.all(np.diff(h) > 0)                        # pulling in closes the joint
        assert abs(h[0]) < 1e-6                               # h0: the motors' zero at 0
        assert np.allclose(tendon_bending_angle(h, *geometry), QUARTER, atol=1e-10)


def test_printed_eq_2_2_is_not_the_inverse_unless_theta0_is_a_right_angle():
    r, d, h0 = 0.006, 0.007, 0.0102

    def printed(h, theta0):
        return -theta0 + np.arccos(((h0 - h) ** 2 - r ** 2 - d ** 2) / (2 * r * d))

    for theta0, agrees in ((math.pi / 2, True), (1.8, False)):
        h = tendon_displacement(0.5, r, d, theta0, h0)
        assert bool(np.isclose(printed(h, theta0), 0.5)) is agrees


def test_moment_arm_is_the_derivative_of_eq_2_1():
    r, d, theta0, h0 = 0.006, 0.007, 1.8, 0.0102
    step = 1e-6
    numeric = (tendon_displacement(QUARTER + step, r, d, theta0, h0)
               - tendon_displacement(QUARTER - step, r, d, theta0, h0)) / (2 * step)
    assert np.allclose(moment_arm(QUARTER, r, d, theta0), numeric, rtol=1e-6)


def _edited(tmp_path, edit):
    data = yaml.safe_load(default_hand_file().read_text())
    edit(data)
    path = tmp_path / "hand.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(wrist={}), ["unknown", "wrist"]),
    (lambda d: d["tendon"].update(stiffness=-1.0), ["stiffness", "out of range"]),
    (lambda d: d["fingers"]["middle"]["tendons"].update(yaw={"weights": {"yaw": 1.0}}),
     ["yaw", "not an actuated"]),
    (lambda d: d["fingers"]["index"]["tendons"].pop("medial"), ["index_medial", "one tendon"]),
    (lambda d: d["fingers"]["ring"]["joints"]["distal"].update(coupled_to="palm"),
     ["coupled_to"]),
    (lambda d: d["fingers"]["thumb"]["tendons"]["t3"].update(
        weights={"rotation": 0.5, "flexion": 0.8}),
     ["surround", "thumb_t3_tendon"]),
    (lambda d: d["tendon_defaults"].update(theta0=1.2), ["monotonic", "theta0"]),
])
def test_bad_descriptions_are_refused_with_the_reason(tmp_path, edit, words):
    with pytest.raises(ConfigError) as error:
        load_hand(_edited(tmp_path, edit))
    for word in words:
        assert word in str(error.value)


def test_prefixes_let_two_hands_share_a_graph():
    left, right = load_hand(prefix="left_"), load_hand(prefix="right_")
    assert set(left.actuator_names).isdisjoint(right.actuator_names)
    assert left.independent_names[0] == "left_index_yaw"


def _urdf_tip(robot, finger, q_all):
    """Forward kinematics read off the URDF alone: compose each joint's origin, then its
    rotation about its axis (z), palm to the tip link."""
    joints = {j.child: j for j in robot.joints}
    chain, link = [], f"{finger}_tip"
    while link in joints:
        chain.append(joints[link])
        link = joints[link].parent
    T = np.eye(4)
    for joint in reversed(chain):
        origin = np.eye(4)
        origin[:3, :3] = rpy_matrix(*joint.origin.rpy)
        origin[:3, 3] = joint.origin.xyz
        T = T @ origin
        if joint.type == "revolute":
            angle = q_all[joint.name]
            rotation = np.eye(4)
            rotation[:2, :2] = [[math.cos(angle), -math.sin(angle)],
                                [math.sin(angle), math.cos(angle)]]
            T = T @ rotation
    return T[:3, 3]


def test_urdf_parses_and_has_the_description_s_kinematics():
    hand = load_hand()
    robot = URDF.from_xml_string(hand_urdf(hand))
    by_name = {j.name: j for j in robot.joints}
    for joint in hand.joints:
        urdf_joint = by_name[joint.name]
        assert urdf_joint.type == ("fixed" if joint.mobility == "L" else "revolute")
        if joint.mobility == "C":
            assert urdf_joint.mimic.joint == joint.coupled_to
        if urdf_joint.type == "revolute":
            assert (urdf_joint.limit.lower, urdf_joint.limit.upper) == pytest.approx(
                (joint.lower, joint.upper))
    rng = np.random.default_rng(3)
    lower, upper = hand.independent_range()
    for _ in range(5):
        q_all = hand.coupling @ rng.uniform(lower, upper)
        named = dict(zip(hand.joint_names, q_all))
        for finger in hand.fingers:
            rows = hand.finger_rows(finger)
            expected, _ = chain_tip(q_all[rows], finger.dh, finger.base)
            assert np.allclose(_urdf_tip(robot, finger.name, named), expected, atol=1e-9)


def test_urdf_command_writes_a_file_and_refuses_a_bad_description(tmp_path, capsys):
    out = tmp_path / "hand.urdf"
    assert urdf_main(["--output", str(out)]) == 0
    assert URDF.from_xml_string(out.read_text()).name == "ub_hand3"
    assert urdf_main(["--description", str(tmp_path / "missing.yaml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_an_unchanged_description_is_read_once_and_an_edited_one_again(tmp_path):
    copy = tmp_path / "hand.yaml"
    copy.write_text(default_hand_file().read_text())
    first = load_hand(copy)
    assert load_hand(copy) is first                  # a live retune parses no YAML
    assert load_hand(copy, "left_") is not first     # another prefix, another hand
    data = yaml.safe_load(copy.read_text())
    data["name"] = "edited_hand"
    copy.write_text(yaml.safe_dump(data, sort_keys=False))
    assert load_hand(copy).name == "edited_hand"
    with pytest.raises(ValueError):
        first.fingers[0].base[0, 0] = 2.0            # what is shared cannot be changed
