"""The recorder under faults: SIGINT finishes the bag with every message; SIGKILL loses
at most what came since the last chunk closed (on size or on time), and
``recorder --recover`` makes the bag whole for rosbags; a full disk stops the recording
with an ERROR and not the control; an existing bag is never overwritten."""
import errno
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader as BagReader
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from node_support.core.bag import bag_file

RECORDER = shutil.which("recorder", path=str(Path(sys.executable).parent))
CHUNK = 16384
PAYLOAD = [f"joint{i:03d}" for i in range(12)]        # about 200 bytes a message
pytestmark = pytest.mark.skipif(RECORDER is None, reason="the recorder executable is not installed")


class Probe:
    """A publisher of numbered messages and a listener of the recorder's diagnostics."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("probe", context=self.context)
        self.publisher = self.node.create_publisher(
            JointState, "probe", QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE))
        self.status: DiagnosticStatus | None = None
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sent = 0

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("recorder"):
                self.status = status

    def written(self) -> int:
        values = {kv.key: kv.value for kv in self.status.values} if self.status else {}
        return int(values.get("written", -1))

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def send(self, count: int, rate: float = 1000.0) -> None:
        """Publish ``count`` numbered messages at about ``rate`` per second (a 1 kHz
        stream, as the graph's)."""
        start = time.monotonic()
        for _ in range(count):
            self.publisher.publish(JointState(name=PAYLOAD, position=[float(self.sent)] * 12))
            self.sent += 1
            while time.monotonic() < start + self.sent / rate:
                self.executor.spin_once(timeout_sec=0.0)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


CHUNK_PERIOD = 0.5    # [s]


@pytest.fixture
def probe():
    p = Probe()
    yield p
    p.close()


@pytest.fixture
def start_recorder():
    """Start recorder processes; every one still running is killed after the test,
    whatever its outcome."""
    started = []

    def start(path: Path, preexec=None, chunk_size: int = CHUNK) -> subprocess.Popen:
        process = subprocess.Popen(
            [RECORDER, "--ros-args", "-p", f"output:={path}", "-p", "topics:=['/probe']",
             "-p", f"chunk_size:={chunk_size}", "-p", f"chunk_period:={CHUNK_PERIOD}",
             "-p", "discovery_period:=0.05"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, preexec_fn=preexec)
        started.append(process)
        return process

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=20)
        process.stdout.close()


def bag_numbers(folder: Path) -> list[int]:
    """Message numbers of a bag as rosbags (not this project's code) reads it."""
    with BagReader(folder) as reader:
        assert reader.message_count == sum(c.msgcount for c in reader.connections)
        return [int(deserialize_message(raw, JointState).position[0])
                for _, _, raw in reader.messages()]


def _numbers_streamed(path: Path) -> list[int]:
    """Message numbers of a possibly truncated file, read front to back."""
    numbers = []
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, McapMessage):
                    numbers.append(int(deserialize_message(record.data, JointState).position[0]))
        except Exception:                 # the truncated tail: stop there
            pass
    return numbers


def _recording(start_recorder, probe, path, preexec=None, **kwargs):
    recorder = start_recorder(path, preexec, **kwargs)
    assert probe.spin_until(lambda: probe.publisher.get_subscription_count() > 0, 20.0), (
        "the recorder never subscribed")
    return recorder


def test_sigint_finishes_the_bag_with_every_message(start_recorder, probe, tmp_path):
    path = tmp_path / "run"
    recorder = _recording(start_recorder, probe, path)
    probe.send(2000)
    assert probe.spin_until(lambda: probe.written() == probe.sent, 30.0), probe.written()
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=20) == 0
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_summary().statistics.message_count == probe.sent
        numbers = [int(deserialize_message(m.data, JointState).position[0])
                   for _, _, m in reader.iter_messages()]
    assert numbers == list(range(probe.sent))
    assert bag_numbers(path) == numbers


def test_a_second_recording_on_the_same_output_leaves_the_first_untouched(
        start_recorder, probe, tmp_path):
    path = tmp_path / "run"
    recorder = _recording(start_recorder, probe, path)
    probe.send(200)
    assert probe.spin_until(lambda: probe.written() == probe.sent, 30.0), probe.written()
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=20) == 0
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    second = start_recorder(path)
    assert second.wait(timeout=60) == 2
    output = second.stdout.read().decode()
    assert "exists" in output and "Traceback" not in output, output
    assert len(output.strip().splitlines()) == 1, output
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before


def test_after_sigkill_recover_makes_the_bag_whole_losing_at_most_one_chunk_period(
        start_recorder, probe, tmp_path):
    """Chunks large enough never to fill: what reaches the disk is what the time-based
    close wrote. Every message the recorder had taken more than a few chunk periods
    before the kill is in the recovered bag."""
    path = tmp_path / "run"
    recorder = _recording(start_recorder, probe, path, chunk_size=1 << 24)
    probe.send(1500)
    assert probe.spin_until(lambda: probe.written() == probe.sent, 30.0), probe.written()
    taken = probe.sent
    probe.spin_until(lambda: False, 6 * CHUNK_PERIOD)       # several time-based closes
    probe.send(100)                                          # then messages it may lose
    recorder.kill()
    recorder.wait(timeout=20)
    with pytest.raises(Exception):
        bag_numbers(path)                    # no summary yet: a seeking reader refuses it
    result = subprocess.run([RECORDER, "--recover", str(path)], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    numbers = bag_numbers(path)
    assert numbers == list(range(len(numbers)))              # a prefix, no gap
    assert taken <= len(numbers) <= probe.sent, (taken, len(numbers), probe.sent)
    assert f"{len(numbers)} messages recovered" in result.stdout


def test_recover_refuses_a_folder_that_is_no_bag_in_one_line(tmp_path):
    result = subprocess.run([RECORDER, "--recover", str(tmp_path / "nothing")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Fix:" in result.stderr


def test_a_chunk_full_before_the_kill_reads_back_unrecovered_with_a_streaming_reader(
        start_recorder, probe, tmp_path):
    path = tmp_path / "run"
    recorder = _recording(start_recorder, probe, path)
    probe.send(2000)
    assert probe.spin_until(lambda: probe.written() == probe.sent, 30.0), probe.written()
    recorder.kill()
    recorder.wait(timeout=20)
    numbers = _numbers_streamed(bag_file(path))
    assert numbers == list(range(len(numbers)))             # a prefix, no gap
    message_bytes = len(serialize_message(JointState(name=PAYLOAD, position=[0.0] * 12)))
    lost = probe.sent - len(numbers)
    assert 0 <= lost * message_bytes <= CHUNK + message_bytes, (lost, len(numbers))
    assert len(numbers) > 0


def _small_disk():
    """In the recorder's process only: files may not grow past 64 KiB (a full disk),
    and the signal that would kill the process is ignored so writes fail instead."""
    resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def test_a_full_disk_stops_the_recording_with_an_error_not_the_recorder(start_recorder, probe,
                                                                        tmp_path):
    path = tmp_path / "run"
    recorder = _recording(start_recorder, probe, path, preexec=_small_disk)
    probe.send(3000)
    assert probe.spin_until(lambda: probe.status is not None
                            and probe.status.level == DiagnosticStatus.ERROR, 20.0)
    assert "recording stopped" in probe.status.message
    assert recorder.poll() is None                           # still running
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=20) == 0
    numbers = _numbers_streamed(bag_file(path))
    assert numbers == list(range(len(numbers))) and len(numbers) > 0
    assert bag_file(path).stat().st_size <= 65536


def test_a_full_disk_in_the_graph_leaves_the_control_running(make_graph):
    """In-process: the recorder's file starts failing with ENOSPC mid-run."""
    graph = make_graph("initial: {theta: 0.0, stiffness: 80.0}\nsegments:\n  - duration: 2.0\n")
    graph.run_until(0.2)
    recorder = graph.nodes["recorder"]

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    recorder._stream.write = full
    graph.run_until(0.8)
    assert recorder.status.error and "No space left" in recorder.status.message
    assert recorder.status.counters["dropped"] > 0
    assert graph.nodes["supervisor"].watchdog.enabled
    assert graph.nodes["daq_bridge"].counters["missed_commands"] == 0
