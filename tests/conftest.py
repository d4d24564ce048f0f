"""Fixtures for tests that run the whole graph in one process."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "dlr_joint.yaml"
RIG_CONFIG = ROOT / "config" / "tendon_rig.yaml"


@pytest.fixture
def context():
    """A fresh rclpy Context for nodes built in the test's own process."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def make_graph(tmp_path, monkeypatch):
    """Build a LockstepGraph from config/dlr_joint.yaml with a trajectory of the test's
    own. A test's graphs run one after another: building one closes the one before
    (left open, its latched set-points stay on the shared domain, and the next graph's
    supervisor takes their later stamps for the newest and judges its own streams
    silent), and the last is closed after the test."""
    from ubhand_bringup.lockstep_graph import LockstepGraph, configured_nodes

    monkeypatch.chdir(ROOT)
    built = 0
    open_graphs = []

    def build(trajectory_yaml: str, overrides=None, nodes=None, config=CONFIG, **kwargs):
        nonlocal built
        while open_graphs:
            open_graphs.pop().close()
        trajectory = tmp_path / f"trajectory{built}.yaml"
        trajectory.write_text(trajectory_yaml)
        merged = {"trajectory": {"trajectory_file": str(trajectory)},
                  "recorder": {"output": str(tmp_path / f"run{built}")}}
        built += 1
        for name, values in (overrides or {}).items():
            merged.setdefault(name, {}).update(values)
        if nodes is None:      # robot_state only where a test asks for it: it costs ~10 %
            nodes = [n for n in configured_nodes(config) if n != "robot_state"]
        graph = LockstepGraph(config, overrides=merged, nodes=nodes, **kwargs)
        open_graphs.append(graph)
        return graph

    yield build
    for graph in open_graphs:
        graph.close()
