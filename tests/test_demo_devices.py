"""dlr_demo runs the other single-joint devices' configs to a summary of their own: the
tendon rig's tension tracking, the pendulum's swing-up (issue: both ended in a traceback
in the DLR joint's tracking summary)."""
import re

from conftest import ROOT
from ubhand_bringup.demo import main as dlr_demo


def run_demo(config, duration, tmp_path, capfd, monkeypatch):
    monkeypatch.chdir(ROOT)
    code = dlr_demo(["--config", config, "--reality-friction", "0", "--duration", duration,
                     "--name", str(tmp_path / "run")])
    captured = capfd.readouterr()
    assert "Traceback" not in captured.err
    return code, captured.out


def test_the_tendon_rig_reports_its_tension_tracking(tmp_path, capfd, monkeypatch):
    code, out = run_demo("config/tendon_rig.yaml", "1.0", tmp_path, capfd, monkeypatch)
    assert code == 0, out
    line = next(l for l in out.splitlines() if "tension tracking" in l)
    rms = float(re.search(r"RMS ([0-9.]+) N", line).group(1))
    assert rms >= 0.0
    assert "tendon-sheath rig, lockstep simulation" in out
    assert "diagnosis" in out and "DLR joint's" in out


def test_the_pendulum_swing_up_is_caught_and_held_upright(tmp_path, capfd, monkeypatch):
    code, out = run_demo("config/pendulum_swing_up.yaml", "6.5", tmp_path, capfd, monkeypatch)
    assert code == 0, out
    line = next(l for l in out.splitlines() if l.strip().startswith("pendulum"))
    assert "caught at" in line, line
    # Held by the LQR: the last half second within a few hundredths of a radian.
    assert float(re.search(r"final \|theta\| ([0-9.]+) rad", line).group(1)) < 0.05, line


def test_a_config_without_a_summary_is_refused_in_one_line(tmp_path, capfd, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert dlr_demo(["--config", "config/ub_hand.yaml", "--name", str(tmp_path / "x")]) == 2
    err = capfd.readouterr().err
    assert "has no demo summary" in err and "hand_demo" in err and "Traceback" not in err


def test_one_command_runs_a_device_by_name_and_says_which_it_cannot(tmp_path, capfd,
                                                                    monkeypatch):
    from ubhand_bringup.device_demo import main as demo

    monkeypatch.chdir(ROOT)
    out = tmp_path / "rig"
    assert demo(["rig", "--duration", "0.3", "--out", str(out)]) == 0
    captured = capfd.readouterr()
    assert "tendon-sheath rig, lockstep simulation" in captured.out
    assert (out / "metadata.yaml").is_file()                  # the bag where --out says
    assert demo(["two_link"]) == 2
    err = capfd.readouterr().err
    assert "not runnable yet" in err and "Runnable: hand, dlr, rig, pendulum" in err
