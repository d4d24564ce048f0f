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
    own; every graph is closed after the test."""
    from ubhand_control.lockstep_graph import LockstepGraph

    monkeypatch.chdir(ROOT)
    graphs = []

    def build(trajectory_yaml: str, overrides=None, nodes=None, config=CONFIG, **kwargs):
        trajectory = tmp_path / f"trajectory{len(graphs)}.yaml"
        trajectory.write_text(trajectory_yaml)
        merged = {"trajectory": {"trajectory_file": str(trajectory)},
                  "recorder": {"output": str(tmp_path / f"run{len(graphs)}.mcap")}}
        for name, values in (overrides or {}).items():
            merged.setdefault(name, {}).update(values)
        options = {} if nodes is None else {"nodes": nodes}
        graph = LockstepGraph(config, overrides=merged, **options, **kwargs)
        graphs.append(graph)
        return graph

    yield build
    for graph in graphs:
        graph.close()
