"""The comedi backend's real binding code, end to end, on a stand-in comedilib whose board
is the simulated DLR joint (the thesis's virtual COMEDI board, in user space)."""
import errno
import math
import re

import numpy as np
import pytest

from conftest import ROOT
from graph_helpers import record
from daq_bridge.core.backends import Status
from daq_bridge.core.channels import load_channel_map
from daq_bridge.core.comedi import ComediBackend
from daq_bridge import stub as comedi_stub
from tendon_sim.core.virtual_board import VirtualBoard
from tendon_sim.nodes.plant_node import SCHEMA as PLANT_SCHEMA
from tendon_sim.core.plants import build_plant

pytestmark = pytest.mark.skipif(comedi_stub.COMPILER is None,
                                reason="no C compiler (cc) here to build the comedilib stand-in")
CHANNELS = ROOT / "config" / "dlr_joint_channels.yaml"


@pytest.fixture(scope="module")
def stub_path(tmp_path_factory):
    return comedi_stub.build(tmp_path_factory.mktemp("stub"))


@pytest.fixture
def stub(stub_path):
    s = comedi_stub.Stub(stub_path)
    yield s
    s.lib.stub_reset()


@pytest.fixture
def device(tmp_path):
    path = tmp_path / "comedi0"
    path.write_text("")
    return str(path)


def plant_board(channel_map_path=CHANNELS):
    config = {k: f.default for k, f in PLANT_SCHEMA.items()}
    config.update(channel_map=str(channel_map_path))
    model, x0 = build_plant(config)
    return VirtualBoard(model, load_channel_map(channel_map_path), x0)


def backend(stub, device, channel_map=CHANNELS, **kwargs):
    return ComediBackend(load_channel_map(channel_map), device, stub.path, **kwargs)


def test_reads_encoders_and_writes_torques_like_the_board(stub, device):
    board = plant_board()
    board.x[:] = [0.1234, 0.0, -3.0, 0.0, 0.0, 0.0]     # both elements slack: it stays put
    stub.attach(board)
    b = backend(stub, device)
    assert b.configure().ok and b.activate().ok
    result, sample = b.read()
    assert result.ok and sample.time is None
    q = 2 * math.pi / 16384
    assert abs(sample.positions[0] - 0.1234) <= q / 2 + 1e-12
    assert b.write(np.array([0.25, -0.5])).ok
    cmap = load_channel_map(CHANNELS)
    # comedi_from_phys and the sim path give the same codes (one quantization everywhere).
    assert list(stub.ao[:2]) == list(cmap.encode_outputs(np.array([0.25, -0.5]))[:2])
    assert b.deactivate().ok
    assert np.all(np.abs(cmap.decode_outputs(np.array(stub.ao[:]))) < 1e-3)   # zeroed


@pytest.mark.parametrize("setup, expected", [
    (lambda s, d: d + "-missing", "no such device file"),
    (lambda s, d: (s.lib.stub_fail_open(errno.EACCES), d)[1], "permission denied"),
    (lambda s, d: (s.lib.stub_set_board_name(b"ni_pcimio"), d)[1], "board is 'ni_pcimio'"),
    (lambda s, d: (s.lib.stub_remove_subdevice(6), d)[1], "has no counter subdevice"),
    (lambda s, d: (s.lib.stub_set_n_channels(2, 1), d)[1],
     r"analog output channel\(s\) \[1\] .* do not exist"),
])
def test_each_startup_failure_names_the_device_the_expectation_and_the_fix(stub, device, setup,
                                                                           expected):
    path = setup(stub, device)
    result = backend(stub, path).configure()
    assert result.status is Status.ERROR
    assert f"comedi device {path}" in result.message
    assert "Fix:" in result.message
    assert re.search(expected, result.message), result.message


def test_a_missing_library_says_what_to_install(device):
    result = ComediBackend(load_channel_map(CHANNELS), device, "libcomedi-none.so.0").configure()
    assert result.status is Status.ERROR and "apt-get install libcomedi0" in result.message


def test_runtime_read_and_write_errors_are_results(stub, device):
    stub.attach(plant_board())
    b = backend(stub, device)
    assert b.configure().ok and b.activate().ok
    stub.lib.stub_fail_reads_after(0)
    assert b.read()[0].status is Status.ERROR
    stub.lib.stub_fail_writes_after(0)
    assert b.write(np.zeros(2)).status is Status.ERROR


def test_the_multiplexer_serves_one_slot_per_cycle_with_its_own_readings(stub, device,
                                                                          tmp_path):
    actuators = "\n".join(f"  m{i}: {{dac: {i % 4}, slot: {i // 4}, scale: 0.1, limit: 1.0}}"
                          for i in range(16))
    sensors = "\n".join(f"  s{i}: {{adc: 0, slot: {i}, scale: 1.0, joint: s{i}, "
                        f"field: position}}" for i in range(4))
    path = tmp_path / "mux.yaml"
    path.write_text(f"board: s626\nsample_clock: {{counter: 5, period: 0.001}}\n"
                    f"multiplexer: {{select_lines: [0, 1], input_select_lines: [2, 3], "
                    f"slots: 4}}\nactuators:\n{actuators}\nanalog_inputs:\n{sensors}\n"
                    f"encoders:\n  q: {{counter: 0, counts_per_rev: 4096, sign: 1}}\n")
    b = backend(stub, device, channel_map=path)
    assert b.configure().ok and b.activate().ok
    values = np.linspace(-0.8, 0.8, 16)
    seen = {}
    for cycle in range(8):
        stub.ai[0] = 40000 + cycle                     # what the addressed sensor reads now
        result, sample = b.read()
        assert result.ok and sample.slot == cycle % 4
        read = np.flatnonzero(np.isfinite(sample.analog))
        assert list(read) == [cycle % 4]               # only that slot's sensor
        assert b.write(values).ok
        slot = stub.dio[0] + 2 * stub.dio[1]
        assert slot == cycle % 4                       # written to the slot just read
        assert stub.dio[2] + 2 * stub.dio[3] == (cycle + 1) % 4   # next slot addressed
        for dac in range(4):
            seen.setdefault(slot * 4 + dac, []).append(cycle)
            expected = round((values[slot * 4 + dac] / 0.1 + 10) / 20 * 16383)
            assert abs(stub.ao[dac] - expected) <= 1
    # Every actuator written every 4th cycle, no more often.
    assert all(np.all(np.diff(cycles) == 4) for cycles in seen.values())
    assert len(seen) == 16


STEP = """
initial: {theta: 0.0, stiffness: 80.0}
segments:
  - duration: 0.3
  - duration: 0.9
    theta: {shape: step, to: 0.1, tau: 0.01}
"""


NO_PLANT = ["recorder", "supervisor", "trajectory", "kinematics", "joint_control", "daq_bridge"]


def comedi_graph(make_graph, stub, device, nodes=NO_PLANT):
    board = plant_board()
    stub.attach(board)
    return make_graph(STEP, nodes=nodes, board=board,
                      overrides={"daq_bridge": {"backend": "comedi", "device": device,
                                                "comedi_library": stub.path}})


def test_dlr_graph_closes_its_loop_through_the_comedi_backend(make_graph, stub, device):
    graph = comedi_graph(make_graph, stub, device)
    run = record(graph, 1.2)
    bridge = graph.nodes["daq_bridge"]
    assert graph.nodes["supervisor"].watchdog.enabled
    assert bridge.counters["board_errors"] == 0
    # The same steady-state bound as through the sim backend (test_graph_tracking.py).
    assert np.max(np.abs(run["x"][-200:, 0] - 0.1)) < 0.25e-3


def test_a_board_read_error_disables_the_outputs_through_the_supervisor(make_graph, stub,
                                                                         device):
    graph = comedi_graph(make_graph, stub, device, nodes=NO_PLANT[1:])
    record(graph, 0.3)
    bridge, supervisor = graph.nodes["daq_bridge"], graph.nodes["supervisor"].watchdog
    assert supervisor.enabled
    stub.lib.stub_fail_reads_after(0)
    graph.clock.tick()
    graph.spin_until(lambda: not supervisor.enabled, wall_timeout=10.0)
    assert not supervisor.enabled and supervisor.fault.source == "daq_bridge"
    assert bridge.counters["board_errors"] >= 1
    assert "read failed" in supervisor.fault.reason


def _real_comedilib():
    import ctypes.util
    return ctypes.util.find_library("comedi")


@pytest.mark.skipif(_real_comedilib() is None,
                    reason="Debian's libcomedi0 is not installed (make setup-comedi)")
def test_the_real_comedilib_binds_every_call_and_refuses_a_non_device(tmp_path):
    from daq_bridge.core.comedi import load_library

    load_library("libcomedi.so.0")                  # every signature the backend declares
    not_a_device = tmp_path / "comedi0"
    not_a_device.write_text("")
    result = ComediBackend(load_channel_map(CHANNELS), str(not_a_device),
                           "libcomedi.so.0").configure()
    assert result.status is Status.ERROR and "comedi_open failed" in result.message


def test_the_deadline_loop_reads_the_board_once_per_deadline(context, stub, device):
    """``loop: deadline`` (realtime, run by itself): the board is read on run_node's
    absolute deadlines, not on the rclpy timer an in-process graph's executor uses."""
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from daq_bridge.nodes.bridge_node import BridgeNode
    from node_support import ConfigError, run_deadline_loop

    board = plant_board()
    stub.attach(board)
    bridge = BridgeNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=str(CHANNELS)), Parameter("backend", value="comedi"),
        Parameter("device", value=device), Parameter("comedi_library", value=stub.path),
        Parameter("require_enable", value=False), Parameter("loop", value="deadline")])
    executor = EventsExecutor(context=context)
    executor.add_node(bridge)
    try:
        task = bridge.deadline_task
        assert task.period == 1e-3
        run_deadline_loop(executor, task, lambda: bridge.counters["samples"] < 20)
        assert task.timer.is_canceled()
        assert bridge.counters["samples"] == 20 and task.wake.cycles == 20
        assert board.tick == 20 and bridge.counters["board_errors"] == 0
    finally:
        executor.remove_node(bridge)
        executor.shutdown(timeout_sec=1.0)
        bridge.destroy_node()
    with pytest.raises(ConfigError, match="needs a polled board"):
        BridgeNode(context=context, parameter_overrides=[
            Parameter("channel_map", value=str(CHANNELS)), Parameter("loop", value="deadline")])
