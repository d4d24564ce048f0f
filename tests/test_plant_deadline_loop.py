"""A realtime plant with ``loop: deadline`` steps, run by itself, on the deadline loop of
run_node instead of its rclpy timer (which an in-process graph's executor uses); the
default (``timer``) and lockstep have no deadline task."""
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter

from conftest import ROOT
from node_support import run_deadline_loop
from tendon_sim.nodes.plant_node import PlantNode

CHANNELS = str(ROOT / "config" / "dlr_joint_channels.yaml")


def test_the_deadline_loop_steps_the_realtime_plant_once_per_deadline(context):
    plant = PlantNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=CHANNELS), Parameter("mode", value="realtime"),
        Parameter("loop", value="deadline")])
    lockstep = PlantNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=CHANNELS)])
    on_timer = PlantNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=CHANNELS), Parameter("mode", value="realtime")])
    executor = EventsExecutor(context=context)
    executor.add_node(plant)
    try:
        assert getattr(lockstep, "deadline_task", None) is None
        assert getattr(on_timer, "deadline_task", None) is None
        task = plant.deadline_task
        assert task.period == plant.board.channel_map.period
        run_deadline_loop(executor, task, lambda: plant.board.tick < 20)
        assert task.timer.is_canceled()             # the executor no longer steps it
        assert plant.board.tick == 20 and task.wake.cycles == 20
        assert plant.timing.cycles == 20
    finally:
        executor.remove_node(plant)
        executor.shutdown(timeout_sec=1.0)
        plant.destroy_node()
        lockstep.destroy_node()
        on_timer.destroy_node()


def test_a_loop_under_sched_fifo_where_permitted_and_says_why_not_elsewhere():
    import ast
    import subprocess
    import sys

    # In a child: the test process itself stays on the normal scheduler.
    code = ("import os; from node_support.loop import realtime_priority; "
            "refused = realtime_priority(10); "
            "print(repr(refused)); print(os.sched_getscheduler(0) == os.SCHED_FIFO)")
    lines = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, timeout=60).stdout.splitlines()
    refused, fifo = ast.literal_eval(lines[0]), lines[1] == "True"
    assert (refused == "" and fifo) or ("Fix:" in refused and not fifo), lines


def test_the_loops_process_threads_go_just_below_it():
    """The middleware's threads hold locks the loop takes when it serves its callbacks:
    under SCHED_FIFO just below the loop they are never kept from releasing one by the
    normal scheduler."""
    import ast
    import subprocess
    import sys

    code = ("import os, threading; from node_support.loop import realtime_priority, "
            "HELPER_PRIORITY_BELOW; done = threading.Event(); "
            "helper = threading.Thread(target=done.wait); helper.start(); "
            "refused = realtime_priority(20, helpers=True); "
            "print(repr(refused)); "
            "print(repr((os.sched_getscheduler(helper.native_id) == os.SCHED_FIFO, "
            "os.sched_getparam(helper.native_id).sched_priority, "
            "os.sched_getparam(0).sched_priority, 20 - HELPER_PRIORITY_BELOW))); "
            "done.set(); helper.join()")
    lines = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, timeout=60).stdout.splitlines()
    refused = ast.literal_eval(lines[0])
    fifo, helper_priority, loop_priority, expected = ast.literal_eval(lines[1])
    if refused:
        assert "Fix:" in refused and not fifo
    else:
        assert fifo and loop_priority == 20 and helper_priority == expected < loop_priority


def test_the_idle_state_request_is_the_limit_written_and_kept_open(tmp_path):
    import os
    import struct

    from node_support.loop import hold_wakeup_latency

    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    fd, refused = hold_wakeup_latency(7, str(device))
    try:
        assert refused == "" and os.fstat(fd)      # open: the kernel keeps the request
        assert struct.unpack("=i", device.read_bytes()) == (7,)   # [us], a native int32
    finally:
        os.close(fd)
    fd, refused = hold_wakeup_latency(0, str(tmp_path / "missing" / "cpu_dma_latency"))
    assert fd is None and "cannot be opened" in refused and "Fix:" in refused


def test_a_realtime_loop_holds_the_idle_state_request_while_it_runs(monkeypatch, tmp_path):
    """The request ends when the loop does: a graph stopped gives the CPUs back their
    idle states."""
    import os

    from node_support import DeadlineTask, loop

    def is_open(fd):
        try:
            return os.fstat(fd) is not None
        except OSError:
            return False

    request = os.open(tmp_path / "request", os.O_WRONLY | os.O_CREAT)
    monkeypatch.setattr(loop, "realtime_priority", lambda *_, **__: "")
    monkeypatch.setattr(loop, "hold_wakeup_latency", lambda: (request, ""))

    class Executor:
        def spin_once(self, timeout_sec):
            pass

    held = []
    task = DeadlineTask(1e-3, lambda _: held.append(is_open(request)), priority=10)
    run_deadline_loop(Executor(), task, lambda: len(held) < 3)
    assert held == [True] * 3 and not is_open(request)
