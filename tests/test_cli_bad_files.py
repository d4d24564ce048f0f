"""Every command-line tool exits with status 2 and one message naming the file and the
fix when it is given a bad file; nothing is run then."""
import os

import pytest

from tendon_sim.gap.cli import main as sim2real
from ubhand_bringup.demo import main as dlr_demo
from ubhand_bringup.hand_demo import main as hand_demo
from ubhand_description.core.ub_hand_urdf import main as ubhand_urdf


def _bad_trajectory(tmp_path):
    path = tmp_path / "bad_trajectory.yaml"
    path.write_text("initial: {index_medial: 0.0}\nsegments:\n  - duration: -1.0\n")
    return path


def _bad_csv(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,u,q\n0.0,1.0,0.0\n0.001,x,0.1\n")
    return path


def _good_csv(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("t,u,q\n" + "".join(f"{0.01 * i:.2f},0.0,0.0\n" for i in range(50)))
    return path


@pytest.mark.parametrize("command, argv, words", [
    (dlr_demo, ["--config", "no/such/file.yaml"], ["no/such/file.yaml", "Fix"]),
    (hand_demo, ["--config", "no/such/file.yaml"], ["no/such/file.yaml", "Fix"]),
    (hand_demo, ["--trajectory", "{bad}"], ["bad_trajectory.yaml", "duration"]),
    (sim2real, ["diagnose", "{csv}", "--holdout", "{csv}", "--model", "drive"],
     ["bad.csv", "row"]),
    (sim2real, ["diagnose", "missing.csv", "--holdout", "missing.csv", "--model", "drive"],
     ["missing.csv"]),
    (sim2real, ["diagnose", "{run}", "--holdout", "{run}", "--model", "drive"],
     ["run.csv", "the same file", "Fix"]),
    (ubhand_urdf, ["--description", "no/such/hand.yaml"], ["no/such/hand.yaml", "Fix"]),
])
def test_a_bad_file_exits_2_with_a_message(command, argv, words, tmp_path, capsys,
                                           monkeypatch):
    monkeypatch.chdir(__import__("conftest").ROOT)
    # The demos isolate themselves in a demo domain: give the session's back afterwards.
    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(name, os.environ[name])
    argv = [a.replace("{bad}", str(_bad_trajectory(tmp_path))).replace(
        "{csv}", str(_bad_csv(tmp_path))).replace("{run}", str(_good_csv(tmp_path)))
        for a in argv]
    assert command(argv) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err


@pytest.mark.parametrize("command", [dlr_demo, hand_demo])
def test_a_demos_help_says_what_it_does_in_whole_sentences(command, capsys):
    with pytest.raises(SystemExit) as stopped:
        command(["--help"])
    assert stopped.value.code == 0
    text = capsys.readouterr().out
    description = " ".join(text.split("\n\n")[1].split())
    assert description.endswith("."), description
    assert "from the recording itself." in description


@pytest.mark.parametrize("content, words", [
    (None, "cannot be read"),
    ("plant:\n  ros__parameters: {a: [1, 2\n", "not valid YAML at line 3"),
    ("- just\n- a list\n", "expected node sections"),
])
def test_a_bad_params_file_stops_a_node_in_one_line(content, words, tmp_path):
    import subprocess
    import sys

    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_text(content)
    result = subprocess.run(
        [sys.executable, "-c", "from ubhand_control.nodes.trajectory_node import main; main()",
         "--ros-args", "--params-file", str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and str(path) in lines[0], result.stderr
