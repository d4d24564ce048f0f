"""Kinematics task (4 ms): task set-points -> actuator set-points.

``dlr_joint``: the static inverse model of eq. (5.9)/(5.29)-(5.31). Input ``setpoint``
(names ``theta``, ``stiffness``; position = value, velocity = rate); output
``actuator_setpoint`` (names ``alpha``, ``beta``; position [rad], velocity [rad/s], effort
= static element torque on the motor [N m]). A set-point below the slack-free minimum
of eq. (5.11) is raised and counted. With ``dlr_setpoints: motors`` the set-point names
the motors instead (``alpha``, ``beta``: position [rad], velocity [rad/s]), passed through
with effort 0: the identification's pull-up (Fig. 5.9) drives one motor on its own while
the other keeps its element slack, which no joint set-point can ask for.

``tendon_rig``: one tendon whose output tension is the task: ``setpoint`` name
``tension`` (position = T_s [N]) becomes ``actuator_setpoint`` name ``x_act`` with
effort = T_s (the tension the tension controller must produce at the load).

``ub_hand``: one or more UB Hands (``hand_files``, each with its ``hand_prefixes``
entry), through :mod:`ubhand_control.core.hand_kinematics`. ``mode``:

* ``joint``: ``setpoint`` names any of the hands' independent joints (position [rad],
  velocity [rad/s]); joints not named keep their last set-point (0 at start);
* ``fingertip``: ``setpoint`` names ``<finger>_tip_x``/``_y``/``_z`` (position [m],
  velocity [m/s], hand frame: ``frame_id`` the URDF's ``<hand>_palm`` or ''); inverse
  kinematics per finger, warm-started;
* ``impedance``: fingertip targets as above, and the Cartesian impedance law (2.3)-(2.7)
  with ``impedance_stiffness``/``impedance_damping`` on the fingertips, from the joints
  estimated from ``motor_states`` (motor angles and actuator tensions);

``actuator_setpoint`` then names every tendon: position = motor angle [rad], velocity
[rad/s], effort = tendon tension [N] (static holding tension, or the impedance law's).

``pendulum``: the arm angle the balance controller holds: ``setpoint`` name ``alpha``
becomes ``actuator_setpoint`` name ``v`` with position = alpha_ref [rad], velocity = its
rate.

A malformed set-point is refused and counted, and the last good one is kept.

Realtime: the task runs every ``period`` on the latest set-point (``cycle``: on its timer,
``cycle_timer``, when it runs alone; ``tasks`` runs it on absolute deadlines after the
trajectory's, :mod:`ubhand_bringup.tasks`). Lockstep: it runs on each set-point as it
comes and stamps its output with the set-point's stamp, so that the
actuator set-point for a grid point of simulated time does not depend on when this
process got to it (the impedance mode's measured joints are the newest this process has
read, and do).
"""
from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from node_support import (ConfigError, Field, StatusReporter, Streams, declare_validated,
                          is_lockstep, joint_state, node_options, read_joint_state,
                          read_partial_joint_state, run_node, setpoint_qos, stream_qos)
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand

from ..core.dlr_inverse import inverse_model
from ..core.filters import StateVariableFilter
from ..core.hand_kinematics import HandKinematics


SETPOINT_NAMES = {"dlr_joint": ("theta", "stiffness"), "tendon_rig": ("tension",),
                  "pendulum": ("alpha",)}
ACTUATOR_NAMES = {"dlr_joint": ("alpha", "beta"), "tendon_rig": ("x_act",), "pendulum": ("v",)}
HAND_MODES = ("joint", "fingertip", "impedance")
AXES = ("x", "y", "z")

SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=(*SETPOINT_NAMES, "ub_hand")),
    "hand_files": Field("str_list", default=[""],
                        doc="ub_hand: description YAML per hand; '' = the packaged UB Hand 3"),
    "hand_prefixes": Field("str_list", default=[""], doc="ub_hand: name prefix per hand"),
    "mode": Field("str", default="joint", choices=HAND_MODES, doc="ub_hand: set-point space"),
    "pretension": Field("float", default=0.5, low=0.0, doc="ub_hand: least tendon tension [N]"),
    "impedance_stiffness": Field("float", default=30.0, positive=True,
                                 doc="ub_hand impedance: K_d [N/m]"),
    "impedance_damping": Field("float", default=0.0, low=0.0,
                               doc="ub_hand impedance: D_d [N s/m]"),
    "posture_stiffness": Field("float", default=0.05, low=0.0,
                               doc="ub_hand impedance: null-space posture [N m/rad]"),
    "rate_bandwidth": Field("float", default=60.0, positive=True,
                            doc="ub_hand impedance: joint-rate filter bandwidth [rad/s]"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "dlr_setpoints": Field("str", default="joint", choices=("joint", "motors"),
                           doc="dlr_joint: joint = theta and stiffness through the inverse "
                               "model; motors = alpha and beta angles passed through"),
    "period": Field("float", default=0.004, positive=True, doc="task period [s]"),
    "load_torque": Field("float", default=0.0, doc="known load torque T_l [N m]"),
    "stiffness_threshold": Field("float", default=-1.0,
                                 doc="S_T [N m/rad]; negative = the description's"),
}


class KinematicsNode(Node):
    def __init__(self, **kwargs):
        super().__init__("kinematics", **node_options(), **kwargs)
        self.config = declare_validated(self, SCHEMA)
        if self.config["device"] == "ub_hand":
            self._init_hand()
            return
        description = load_dlr_joint(self.config["description_file"] or None)
        self.params = description.params
        self.threshold = (self.config["stiffness_threshold"]
                          if self.config["stiffness_threshold"] >= 0
                          else description.limits.stiffness_threshold)
        qos = setpoint_qos(is_lockstep(self))
        self.streams = Streams(self)
        self._pub = self.streams.writer(JointState, "actuator_setpoint", qos)
        self.streams.reader(JointState, "setpoint", self._on_setpoint, qos)
        self.status = StatusReporter(self, "kinematics", {"cycles": 0, "setpoints": 0,
                                                         "rejected_setpoints": 0, "raised": 0})
        self._setpoint = None
        self._last_good = None
        self._lockstep = is_lockstep(self)
        motors = self.config["device"] == "dlr_joint" and self.config["dlr_setpoints"] == "motors"
        self._setpoint_names = (ACTUATOR_NAMES["dlr_joint"] if motors
                                else SETPOINT_NAMES[self.config["device"]])
        self._stamp = None
        self._schedule(self._cycle)

    def _schedule(self, cycle) -> None:
        """``cycle`` as the task's period work; realtime, on its own timer until a loop
        that runs it takes over (``cycle_timer``)."""
        self.cycle = cycle
        self.cycle_timer = (None if self._lockstep
                            else self.create_timer(self.config["period"], cycle))

    def _on_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, self._setpoint_names,
                                          ("position", "velocity"))
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused a set-point: {reason}"
            return
        self.status.counters["setpoints"] += 1
        self._setpoint = values
        if self._lockstep:
            self._stamp = msg.header.stamp
            self._cycle()

    def _cycle(self) -> None:
        if self._setpoint is None:
            return
        self.status.counters["cycles"] += 1
        if self.config["device"] == "tendon_rig":
            self._pub.publish(joint_state(self, ACTUATOR_NAMES["tendon_rig"], position=[0.0],
                                          velocity=[0.0], effort=self._setpoint["position"],
                                          stamp=self._stamp))
            return
        if self.config["device"] == "pendulum" or self.config["dlr_setpoints"] == "motors":
            self._pub.publish(joint_state(self, ACTUATOR_NAMES[self.config["device"]],
                                          position=self._setpoint["position"],
                                          velocity=self._setpoint["velocity"],
                                          effort=[0.0] * len(self._setpoint["position"]),
                                          stamp=self._stamp))
            return
        (theta, stiffness), (theta_dot, stiffness_dot) = (self._setpoint["position"],
                                                          self._setpoint["velocity"])
        with np.errstate(over="ignore", invalid="ignore"):     # checked just below
            result = inverse_model(theta, stiffness, self.params, self.threshold,
                                   self.config["load_torque"], theta_dot, stiffness_dot)
        values = (result.alpha, result.beta, result.alpha_dot, result.beta_dot,
                  result.static_torque_alpha, result.static_torque_beta)
        if not all(math.isfinite(v) for v in values):
            # A finite set-point far outside the joint's range overflows the model:
            # refuse it like a malformed one.
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = (f"refused a set-point the inverse model cannot hold: "
                                   f"theta {theta}, stiffness {stiffness}")
            self._setpoint = self._last_good
            if self._lockstep and self._setpoint is not None:
                self._cycle()            # the grid point still gets its actuator set-point
            return
        self._last_good = self._setpoint
        self.status.counters["raised"] += int(result.raised)
        self._pub.publish(joint_state(
            self, ACTUATOR_NAMES["dlr_joint"], position=(result.alpha, result.beta),
            velocity=(result.alpha_dot, result.beta_dot),
            effort=(result.static_torque_alpha, result.static_torque_beta), stamp=self._stamp))

    # -- UB Hand ---------------------------------------------------------------------
    def _init_hand(self) -> None:
        c = self.config
        if len(c["hand_files"]) != len(c["hand_prefixes"]):
            raise ConfigError(f"node '{self.get_name()}' parameters: {len(c['hand_files'])} "
                              f"hand_files for {len(c['hand_prefixes'])} hand_prefixes. Fix: "
                              f"give one prefix per hand ('' for a single hand).")
        try:
            self.hands = HandKinematics([load_hand(path or None, prefix) for path, prefix in
                                         zip(c["hand_files"], c["hand_prefixes"])],
                                        c["pretension"])
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        lockstep = is_lockstep(self)
        self.streams = Streams(self)
        self._pub = self.streams.writer(JointState, "actuator_setpoint", setpoint_qos(lockstep))
        self.streams.reader(JointState, "setpoint", self._on_hand_setpoint,
                            setpoint_qos(lockstep))
        counters = {"cycles": 0, "setpoints": 0, "rejected_setpoints": 0,
                    "unreachable_targets": 0}
        if c["mode"] == "impedance":
            counters["rejected_measurements"] = 0
            self.create_subscription(JointState, "motor_states", self._on_hand_measurement,
                                     stream_qos(lockstep))
        self.status = StatusReporter(self, "kinematics", counters)
        self._q = [np.zeros(len(h.joint_names)) for h in self.hands.hands]
        self._q_rate = [np.zeros(len(h.joint_names)) for h in self.hands.hands]
        self._measured = [None] * len(self.hands.hands)
        self._readings = dict.fromkeys(self.hands.actuator_names)
        # Joint rates for the damping term D_d p', filtered from the 4 ms joint estimates.
        self._rate_filters = [StateVariableFilter(c["rate_bandwidth"], len(h.joint_names))
                              for h in self.hands.hands]
        self._targets: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._setpoint = None
        tip_names = [f"{f}_tip_{a}" for f in self.hands.finger_names for a in AXES]
        self._accepted = self.hands.joint_names if c["mode"] == "joint" else tip_names
        # Fingertip targets are in a hand's frame, the URDF's palm link (REP-103 axes).
        self._frames = {""} | ({f"{h.description.name}_palm" for h in self.hands.hands}
                               if c["mode"] != "joint" else set())
        self._lockstep, self._stamp = lockstep, None
        self._schedule(self._hand_cycle)

    def _on_hand_setpoint(self, msg: JointState) -> None:
        state, reason = read_partial_joint_state(msg, self._accepted, ("position", "velocity"),
                                                 optional=("velocity",))
        if state is not None and state.unknown:
            state, reason = None, f"unknown name(s) {sorted(state.unknown)}"
        if state is not None and msg.header.frame_id not in self._frames:
            state, reason = None, (f"frame_id '{msg.header.frame_id}'; fingertip targets are "
                                   f"in the hand frame {sorted(self._frames - {''})} or "
                                   f"unnamed ('')" if self.config["mode"] != "joint" else
                                   f"frame_id '{msg.header.frame_id}' on joint set-points "
                                   f"(expected '')")
        if state is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused a set-point: {reason}"
            return
        self.status.counters["setpoints"] += 1
        named = [(name, state.values["position"][i], state.values["velocity"][i])
                 for i, name in enumerate(self._accepted) if state.present[i]]
        if self.config["mode"] == "joint":
            for hand, q, rate in zip(self.hands.hands, self._q, self._q_rate):
                for name, value, speed in named:
                    if name in hand.joint_names:
                        i = hand.joint_names.index(name)
                        q[i], rate[i] = value, speed
        else:
            for name, value, speed in named:
                finger, axis = name[:-len("_tip_x")], AXES.index(name[-1])
                p, v = self._targets.setdefault(finger, (np.full(3, np.nan), np.zeros(3)))
                p[axis], v[axis] = value, speed
        self._setpoint = True
        if self._lockstep:
            self._stamp = msg.header.stamp
            self._hand_cycle()

    def _on_hand_measurement(self, msg: JointState) -> None:
        # A multiplexed board's cycle names only some motors: keep each motor's latest
        # reading, and estimate the joints once every motor of a hand has been read.
        names = self.hands.actuator_names
        state, reason = read_partial_joint_state(msg, names, ("position", "effort"))
        if state is None:
            self.status.counters["rejected_measurements"] += 1
            self.status.message = f"refused a measurement: {reason}"
            return
        for i in np.flatnonzero(state.present):
            self._readings[names[i]] = (state.values["position"][i], state.values["effort"][i])
        for i, hand in enumerate(self.hands.hands):
            readings = [self._readings[a] for a in hand.actuator_names]
            if all(r is not None for r in readings):
                angles, tensions = np.array(readings).T
                self._measured[i] = hand.joints_from_motors(angles, tensions)

    def _hand_cycle(self) -> None:
        if self._setpoint is None:
            return
        c = self.config
        self.status.counters["cycles"] += 1
        angles, rates, tensions = [], [], []
        for i, hand in enumerate(self.hands.hands):
            targets = {f: t for f, t in self._targets.items() if f in hand.finger_names
                       and np.all(np.isfinite(t[0]))}
            if c["mode"] == "fingertip":
                for finger, (p_d, v_d) in targets.items():
                    self._q[i], miss = hand.inverse_kinematics(finger, p_d, self._q[i])
                    cols = hand.finger_joints(finger)
                    jac = hand.fingertip(finger, self._q[i])[1][:, cols]
                    self._q_rate[i][cols] = np.linalg.pinv(jac) @ v_d
                    self.status.counters["unreachable_targets"] += int(miss > 1e-3)
            if c["mode"] == "impedance":
                q = self._measured[i]
                if q is None:
                    q = self._q[i]
                eye = np.eye(3)
                q_rate = self._rate_filters[i].update(q, c["period"])
                tau = hand.impedance_torques(
                    q, q_rate, {f: t[0] for f, t in targets.items()},
                    c["impedance_stiffness"] * eye, c["impedance_damping"] * eye,
                    self._q[i], c["posture_stiffness"])
                force, feasible = hand.static_tensions(q, tau)
                self.status.counters["unreachable_targets"] += int(not feasible)
                setpoint = hand.tendon_setpoint(q, None, force)
            else:
                setpoint = hand.tendon_setpoint(self._q[i], self._q_rate[i])
            angles.append(setpoint.angle)
            rates.append(setpoint.rate)
            tensions.append(setpoint.tension)
        self._pub.publish(joint_state(self, self.hands.actuator_names,
                                      position=np.concatenate(angles),
                                      velocity=np.concatenate(rates),
                                      effort=np.concatenate(tensions), stamp=self._stamp))


def main(args=None):
    run_node(KinematicsNode, args)
