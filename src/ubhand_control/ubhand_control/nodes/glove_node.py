"""Glove source (4 ms): hand joint set-points from a data glove, or from a recording.

Each cycle requests a record from the glove (``G``, see
:mod:`ubhand_control.core.glove` for the framing), takes the newest complete record that
has arrived, applies the user's calibration and publishes ``setpoint`` (names = the
calibration's joints, position = angle [rad], velocity = 0). With ``csv_file`` set the
records come from a recorded session instead (columns t, s0..s<n-1>).

Faults never move the set-points: a framing error or an out-of-range value is counted
and the last good value is held; without any good record for the calibration's
``timeout`` (0.1 s by default, 25 cycles) the source stops publishing (safe stop: the
supervisor's set-point timeout then disables the outputs) and reports ERROR; a lost port
is re-opened every ``reopen_period``, and publishing resumes with the next good record.

Lockstep: simulated time advances only once every source has spoken for its grid point,
so the glove publishes on the grid k ``period`` from t = 0 as /clock reaches it
(:class:`node_support.SimulatedTicks`), stamped with the grid point (the rest posture
until the first good record, whose ``timeout`` counts from the start).
A serial glove answers on the wall clock, so in lockstep each cycle waits (for at most
``lockstep_answer_timeout`` of wall time) until the glove has answered its own request:
the cycle at grid point k then takes the glove's k-th answer however slowly the glove
or the machine runs, and a session with the emulator is the same in every run. A
recorded session (``csv_file``) is read by simulated time.
"""
from __future__ import annotations

import select
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from node_support import (Field, SimulatedTicks, StatusReporter, declare_validated,
                          is_lockstep, joint_state, node_options, run_node, setpoint_qos,
                          stamp_from_nanoseconds)

from ..core.glove import REQUEST, FrameParser, load_calibration, load_glove_csv


SCHEMA = {
    "calibration_file": Field("str", doc="glove calibration YAML"),
    "port": Field("str", default="/dev/ttyUSB0", doc="serial device of the glove"),
    "baudrate": Field("int", default=115200, positive=True, doc="[baud]"),
    "csv_file": Field("str", default="", doc="replay this recording instead of the port"),
    "period": Field("float", default=0.004, positive=True, doc="task period [s]"),
    "reopen_period": Field("float", default=0.5, positive=True, doc="[s] between re-opens"),
    "lockstep_answer_timeout": Field(
        "float", default=0.5, positive=True,
        doc="lockstep: wall time [s] a cycle waits for the glove's answer to its request"),
}


class GloveNode(Node):
    def __init__(self, **kwargs):
        super().__init__("glove", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        self.calibration = load_calibration(c["calibration_file"])
        self.parser = FrameParser(self.calibration.sensors)
        self.replay = (load_glove_csv(c["csv_file"], self.calibration.sensors)
                       if c["csv_file"] else None)
        self.status = StatusReporter(self, "glove", {
            "records": 0, "rejected_frames": 0, "rejected_values": 0, "glove_errors": 0,
            "disconnects": 0, "safe_stops": 0})
        self._pub = self.create_publisher(JointState, "setpoint",
                                          setpoint_qos(is_lockstep(self)))
        self.angles = self.calibration.rest()
        self._serial = None
        self._start = None
        self._last_good = None
        self._last_open_attempt = None
        self.stopped = False
        self.lockstep = is_lockstep(self)
        if self.lockstep:
            self.ticks = SimulatedTicks(self, round(c["period"] * 1e9), self._tick)
        else:
            self.create_timer(c["period"], self._cycle)

    # -- sources ---------------------------------------------------------------------
    def _open(self, now: float) -> None:
        import serial

        if self._last_open_attempt is not None and (
                now - self._last_open_attempt < self.config["reopen_period"]):
            return
        self._last_open_attempt = now
        try:
            self._serial = serial.Serial(self.config["port"], self.config["baudrate"],
                                         timeout=0, write_timeout=0)
            self.status.message = f"glove on {self.config['port']}"
            self.status.error = self.stopped       # records, not the port, clear a stop
        except (serial.SerialException, OSError) as error:
            self._serial = None
            # No glove, no set-points: an error, whatever the record timeout says yet.
            self.status.error = True
            self.status.message = f"cannot open {self.config['port']}: {error}"

    def _serial_records(self, now: float) -> list[np.ndarray]:
        import serial

        if self._serial is None:
            self._open(now)
            if self._serial is None:
                return []
        try:
            self._serial.write(REQUEST)
            if self.lockstep:
                records = self._answer()
            else:
                records = self.parser.feed(self._serial.read(self._serial.in_waiting or 1))
        except (serial.SerialException, OSError) as error:
            self.status.counters["disconnects"] += 1
            self.status.message = f"lost {self.config['port']}: {error}"
            self._serial.close()
            self._serial = None
            return []
        # The parser counts for the node's whole life; the report shows its totals.
        self.status.counters["rejected_frames"] = self.parser.framing_errors
        self.status.counters["glove_errors"] = len(self.parser.glove_errors)
        return records

    def _answer(self) -> list[np.ndarray]:
        """Lockstep: what the glove sends until it has answered this cycle's request (a
        record, an error reply or a bad frame), read for at most
        ``lockstep_answer_timeout`` of wall time; a late answer is taken next cycle."""
        answers = self._answers_parsed()
        deadline = time.monotonic() + self.config["lockstep_answer_timeout"]
        records = []
        while True:
            # Nonblocking (timeout 0); a port that reports data it does not give raises.
            records += self.parser.feed(self._serial.read(self._serial.in_waiting or 1))
            remaining = deadline - time.monotonic()
            if records or self._answers_parsed() > answers or remaining <= 0:
                return records
            select.select([self._serial.fileno()], [], [], remaining)

    def _answers_parsed(self) -> int:
        """The parser's answers that carry no record: error replies and bad frames."""
        return len(self.parser.glove_errors) + self.parser.framing_errors

    def _replay_records(self, now: float) -> list[np.ndarray]:
        times, raw = self.replay
        if self._start is None:
            self._start = now
        index = np.searchsorted(times, now - self._start, side="right") - 1
        return [raw[index]] if index >= 0 else []

    # -- the task --------------------------------------------------------------------
    def _tick(self, tick: int) -> None:
        """Lockstep: the grid point ``tick`` [ns], stamped with it."""
        if self._last_good is None:
            self._last_good = tick * 1e-9               # the timeout counts from the start
        self._run(tick * 1e-9, stamp_from_nanoseconds(tick))

    def _cycle(self) -> None:
        self._run(self.get_clock().now().nanoseconds * 1e-9, None)

    def _run(self, now: float, stamp) -> None:
        records = self._replay_records(now) if self.replay else self._serial_records(now)
        if records:
            self.angles, refused = self.calibration.apply(records[-1], self.angles)
            self.status.counters["records"] += 1
            self.status.counters["rejected_values"] += refused
            self._last_good = now
            if self.stopped:
                self.stopped, self.status.error = False, False
                self.status.message = "glove records again"
                self.status.publish()
        silent = self._last_good is None or now - self._last_good > self.calibration.timeout
        if silent:
            if self._last_good is not None and not self.stopped:
                self.stopped, self.status.error = True, True
                self.status.counters["safe_stops"] += 1
                self.status.message = (f"no good glove record for {now - self._last_good:.3f} s "
                                       f"(timeout {self.calibration.timeout} s): safe stop")
                self.status.publish()
            return
        self._pub.publish(joint_state(self, self.calibration.names, position=self.angles,
                                      velocity=np.zeros(len(self.angles)), stamp=stamp))

    def destroy_node(self):
        if self._serial is not None:
            self._serial.close()
        return super().destroy_node()


def main(args=None):
    run_node(GloveNode, args)
