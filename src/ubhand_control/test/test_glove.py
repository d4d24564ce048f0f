"""The glove source through a pseudo-terminal: framing, calibration, faults, safe stop."""
import os
import time
import tty
from contextlib import contextmanager

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from node_support import setpoint_qos
from ubhand_control.core.glove import FrameParser, load_calibration
from ubhand_control.nodes.glove_node import GloveNode
from ubhand_description.core.validation import ConfigError

CALIBRATION = """
sensors: 4
timeout: 0.1
joints:
  - {name: a, sensor: 0, gain: 0.01, offset: -0.5, min: -0.5, max: 2.0}
  - {name: b, sensor: 2, gain: 0.005, offset: 0.0, min: 0.0, max: 0.5}
"""


def record(*raw):
    return bytes([0x47, *raw, 0x00])


def test_parser_returns_only_whole_valid_records():
    parser = FrameParser(4)
    assert [r.tolist() for r in parser.feed(record(1, 2, 3, 4))] == [[1, 2, 3, 4]]
    assert parser.feed(record(1, 2, 3)[:3]) == []                 # incomplete: wait
    assert [r.tolist() for r in parser.feed(bytes([3, 4, 0]))] == [[1, 2, 3, 4]]
    assert parser.feed(b"\x47\x01\x02\x00") == [] and parser.framing_errors == 1   # short
    assert parser.feed(b"xyzw\x00") == [] and parser.framing_errors == 2            # header
    assert parser.feed(b"eg\x00") == [] and parser.glove_errors == ["g"]
    assert [r.tolist() for r in parser.feed(record(9, 9, 9, 9))] == [[9, 9, 9, 9]]


def test_calibration_is_validated(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_text(CALIBRATION.replace("sensor: 2", "sensor: 7"))
    with pytest.raises(ConfigError, match="sensor 7 is beyond the 4 bytes"):
        load_calibration(path)
    path.write_text(CALIBRATION.replace("gain: 0.005", "gian: 0.005"))
    with pytest.raises(ConfigError, match="unknown key"):
        load_calibration(path)


class Harness:
    """The glove node on the slave side of a pty; the test plays the glove on the master."""

    def __init__(self, tmp_path):
        self.master, slave = os.openpty()
        tty.setraw(slave)
        tty.setraw(self.master)
        self.slave_name = os.ttyname(slave)
        self._slave = slave
        calibration = tmp_path / "cal.yaml"
        calibration.write_text(CALIBRATION)
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = GloveNode(context=self.context, parameter_overrides=[
            Parameter("calibration_file", value=str(calibration)),
            Parameter("port", value=self.slave_name)])
        self.listener = Node("listener", context=self.context)
        self.received = []
        self.listener.create_subscription(JointState, "setpoint",
                                          lambda m: self.received.append(list(m.position)),
                                          setpoint_qos(False))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.listener)

    def send(self, data: bytes):
        # pyserial flushes the input when it opens the port: send only once it is open.
        assert self.spin_until(lambda: self.node._serial is not None)
        os.write(self.master, data)

    def spin_until(self, predicate, timeout=5.0):
        deadline = time.monotonic() + timeout
        while not predicate() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)
            try:
                os.read(self.master, 4096) if self.master is not None else None   # requests
            except (BlockingIOError, OSError):
                pass
        return predicate()

    def close(self):
        self.node.destroy_node()
        self.listener.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)
        for fd in (self.master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass


@pytest.fixture
def glove(tmp_path):
    h = Harness(tmp_path)
    os.set_blocking(h.master, False)
    yield h
    h.close()


@contextmanager
def glove_node(tmp_path, **parameters):
    """A glove node with the test's calibration and ``parameters``, and the positions it
    publishes; destroyed, with its context, however the test ends."""
    calibration = tmp_path / "cal.yaml"
    calibration.write_text(CALIBRATION)
    context = Context()
    rclpy.init(context=context)
    try:
        node = GloveNode(context=context, parameter_overrides=[
            Parameter("calibration_file", value=str(calibration))]
            + [Parameter(name, value=value) for name, value in parameters.items()])
        try:
            published = []
            publish = node._pub.publish
            node._pub.publish = lambda msg: (published.append(list(msg.position)),
                                             publish(msg))
            yield node, published
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_good_records_become_calibrated_setpoints(glove):
    glove.send(record(100, 7, 60, 7))
    assert glove.spin_until(lambda: glove.received and glove.received[-1] != [0.0, 0.0])
    assert np.allclose(glove.received[-1], [100 * 0.01 - 0.5, 60 * 0.005])


def test_framing_errors_and_out_of_range_values_hold_the_last_good_value(glove):
    glove.send(record(100, 7, 60, 7))
    assert glove.spin_until(lambda: glove.node.status.counters["records"] >= 1)
    good = [0.5, 0.3]
    glove.send(b"\x47\x05\x00" + b"junk\x00")                         # two framing errors
    assert glove.spin_until(lambda: glove.node.status.counters["rejected_frames"] >= 2)
    glove.send(record(120, 7, 250, 7))                                  # b = 1.25 > max 0.5
    assert glove.spin_until(lambda: glove.node.status.counters["rejected_values"] == 1)
    assert glove.spin_until(lambda: np.allclose(glove.received[-1], [0.7, 0.3]))
    assert all(np.allclose(p, good) or np.allclose(p, [0.7, 0.3]) or p == [0.0, 0.0]
               for p in glove.received)                                 # never a bad value


def test_a_disconnected_port_holds_then_stops_safely(glove):
    glove.send(record(100, 7, 60, 7))
    assert glove.spin_until(lambda: glove.node.status.counters["records"] >= 1)
    os.close(glove.master)                                              # unplugged
    glove.master = None
    assert glove.spin_until(lambda: glove.node.stopped, timeout=5.0)
    assert glove.node.status.counters["disconnects"] >= 1
    assert glove.node.status.error and "safe stop" in glove.node.status.message
    silence = float(glove.node.status.message.split("for ")[1].split(" s")[0])
    assert silence >= glove.node.calibration.timeout           # not before it (ms rounding)
    assert all(np.allclose(p, [0.5, 0.3]) for p in glove.received[-3:])   # held, no jump
    # Stopped publishing: counted where the node publishes, since a sample published
    # just before the stop may still be on its way to the listener.
    published, publish = [], glove.node._pub.publish
    glove.node._pub.publish = lambda msg: (published.append(msg), publish(msg))
    glove.spin_until(lambda: False, timeout=0.2)
    assert published == []


def test_a_recorded_session_replays_through_the_calibration(tmp_path):
    csv = tmp_path / "session.csv"
    csv.write_text("t,s0,s1,s2,s3\n0.0,100,1,60,1\n0.05,150,1,80,1\n")
    with glove_node(tmp_path, csv_file=str(csv)) as (node, _):
        executor = SingleThreadedExecutor(context=node.context)
        try:
            executor.add_node(node)
            deadline = time.monotonic() + 5.0
            while not np.allclose(node.angles, [1.0, 0.4]) and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.005)
            assert np.allclose(node.angles, [1.0, 0.4])
        finally:
            executor.shutdown()


def test_the_emulator_speaks_the_protocol_the_parser_reads():
    from ubhand_control.core.glove_emulator import GloveEmulator

    emulator = GloveEmulator(18, flexion=[5, 6], cycle=2.0, period=0.004)
    parser = FrameParser(18)
    first = parser.feed(emulator.answer(b"Gx"))        # one record per request byte
    assert len(first) == 1 and parser.framing_errors == 0
    assert first[0][5] == first[0][6] == 1 and first[0][0] == 128    # open, rest mid-range
    emulator.answer(b"G" * 248)
    (half,) = parser.feed(emulator.answer(b"G"))       # the 251st record: t = 1.000 s
    assert half[5] == 254 and half[0] == 128            # closed at half the cycle
    assert parser.framing_errors == 0
    unplugged = GloveEmulator(18, flexion=[5], unplugged=True)
    assert parser.feed(unplugged.answer(b"G")) == [] and parser.glove_errors == ["g"]


class LateGlove:
    """The emulator's records, each answered ``delay`` seconds after its request."""

    def __init__(self, delay):
        from ubhand_control.core.glove_emulator import GloveEmulator

        self.emulator = GloveEmulator(4, flexion=[0, 2], cycle=0.4, period=0.004)
        self.delay = delay

    def answer(self, received):
        time.sleep(self.delay)
        return self.emulator.answer(received)


def test_in_lockstep_grid_point_k_takes_the_gloves_kth_record_however_late_it_comes(
        tmp_path):
    """The emulator's motion is a function of the records it has sent, so a lockstep
    session is reproducible only if each cycle takes the answer to its own request: a
    glove that answers 20 ms late (five periods) must still give grid point k the k-th
    record, never the rest posture or a held value."""
    from ubhand_control.core.glove_emulator import GloveEmulator
    from ubhand_control.glove_emulator import serve_pty

    path, stop, thread = serve_pty(LateGlove(delay=0.02))
    try:
        with glove_node(tmp_path, port=path, use_sim_time=True) as (node, published):
            for k in range(1, 30):
                node.ticks.reach(k * 4_000_000)
            expected = GloveEmulator(4, flexion=[0, 2], cycle=0.4, period=0.004)
            raw_a = [expected.raw(k * 0.004)[0] for k in range(1, 30)]
            assert len(set(raw_a)) > 20                   # the records differ tick by tick
            assert np.allclose([p[0] for p in published], [r * 0.01 - 0.5 for r in raw_a])
            assert node.status.counters["records"] == 30 and not node.stopped
    finally:
        stop.set()
        thread.join()


def test_in_lockstep_a_silent_glove_still_stops_safely_on_its_simulated_timeout(tmp_path):
    """Each cycle's wait for an answer is bounded: a glove that never answers is stopped
    after the calibration's 0.1 s of simulated time (grid point 0.104 s)."""
    master, slave = os.openpty()
    try:
        tty.setraw(slave)
        with glove_node(tmp_path, port=os.ttyname(slave), use_sim_time=True,
                        lockstep_answer_timeout=0.01) as (node, published):
            for k in range(1, 25):
                node.ticks.reach(k * 4_000_000)
            assert not node.stopped and published == [[0.0, 0.0]] * 24   # the rest posture
            node.ticks.reach(26 * 4_000_000)
            assert node.stopped and node.status.counters["safe_stops"] == 1
            assert len(published) == 24 and "safe stop" in node.status.message
    finally:
        os.close(master)
        os.close(slave)
