"""dlr_demo runs the other single-joint devices' configs to a summary of their own: the
tendon rig's tension tracking, the pendulum's swing-up (issue: both ended in a traceback
in the DLR joint's tracking summary)."""
import re

import pytest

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


def test_one_command_runs_a_device_by_name_and_refuses_an_unknown_one(tmp_path, capfd,
                                                                     monkeypatch):
    from ubhand_bringup.device_demo import main as demo

    monkeypatch.chdir(ROOT)
    out = tmp_path / "rig"
    assert demo(["rig", "--duration", "0.3", "--out", str(out)]) == 0
    captured = capfd.readouterr()
    assert "tendon-sheath rig, lockstep simulation" in captured.out
    assert (out / "metadata.yaml").is_file()                  # the bag where --out says
    with pytest.raises(SystemExit) as refused:
        demo(["no_such_device"])
    assert refused.value.code == 2
    err = capfd.readouterr().err
    assert "invalid choice: 'no_such_device'" in err
    assert "{hand,glove,dlr,rig,pendulum,two_link,identification}" in err


def test_the_emulated_glove_closes_the_hand_through_the_kinematics_task(tmp_path, capfd,
                                                                        monkeypatch):
    """``demo glove``: the CyberGlove emulator on a pseudo-terminal, read by the glove
    node through pyserial, its calibrated set-points taken by the hand's kinematics task.
    The emulated hand closes over 1 s (raw 1 -> 254 on the flexion sensors, the shipped
    calibration's 0.006184 rad per unit: 0 -> 1.565 rad on index_proximal)."""
    import numpy as np
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_nanoseconds
    from node_support.core.bag import bag_file
    from ubhand_bringup.device_demo import main as demo
    from ubhand_control.core.glove import load_calibration
    from ubhand_control.glove_emulator import emulator_for

    monkeypatch.chdir(ROOT)
    out = tmp_path / "glove"
    assert demo(["glove", "--duration", "1.0", "--out", str(out)]) == 0
    captured = capfd.readouterr()
    assert "set-points from the glove (emulated)" in captured.err
    assert "outputs enabled, no fault" in captured.out, captured.out
    calibration = load_calibration(ROOT / "config" / "glove_calibration.yaml")
    setpoints, truth = [], {}
    with open(bag_file(out), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/setpoint", "/plant/state"]):
            named = dict(zip(msg.name, msg.position))
            if channel.topic == "/setpoint":
                assert list(msg.name) == calibration.names
                setpoints.append((stamp_nanoseconds(msg.header.stamp), named))
            else:
                truth[stamp_nanoseconds(msg.header.stamp)] = named
    stamps = np.array([t for t, _ in setpoints])
    assert stamps[0] == 0 and np.all(np.diff(stamps) == 4_000_000)   # every grid point
    # Grid point k takes the emulator's k-th record: the session is the same in every
    # run, however slowly the emulator on the pty answers beside busy processes.
    emulator, angles = emulator_for(calibration), calibration.rest()
    for k, (_, named) in enumerate(setpoints):
        angles, _ = calibration.apply(emulator.raw(k * 0.004).astype(float), angles)
        assert np.allclose([named[n] for n in calibration.names], angles), k
    index = [named["index_proximal"] for _, named in setpoints]
    assert index[0] == 0.0 and max(index) > 1.4
    last_stamp, last = setpoints[-1]
    assert abs(truth[last_stamp]["index_proximal"] - last["index_proximal"]) < np.radians(8)


def test_the_two_link_demo_runs_both_chapters_and_writes_its_plots(tmp_path, capsys):
    from ubhand_bringup.device_demo import main as demo

    out = tmp_path / "arms"
    assert demo(["two_link", "--duration", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "chapter 4" in printed and "chapter 6" in printed
    # Chapter 4 in continuous time: the linearized loop tracks (docs/arms.md: 1e-4 rad).
    error = float(re.search(r"position error max ([0-9.e+-]+) rad", printed).group(1))
    assert error < 1e-4
    assert (out / "chapter6_case_study.png").stat().st_size > 0
    assert (out / "chapter4_tracking.png").stat().st_size > 0


def test_the_chapter_6_divergence_needs_the_inertias_read_about_the_axes():
    """Table 6.1's I read about the joint axes: the centre-of-mass inertia I - m a_c^2 < 0
    and, by hand with c = cos q2, det M = (I1 + I2 + m a1^2 + 2 m a1 a_c c) I2
    - (I2 + m a1 a_c c)^2 (its terms in c cancel), zero where c^2 = ((I1 + m a1^2) I2) /
    (m a1 a_c)^2. D = 1 then diverges on the
    -2 rad step at 10 s; with the table as printed it does not, nor D = 8 either way."""
    import math

    from ubhand_bringup.two_link_demo import axis_reading, case_study, singular_q2
    from ubhand_description.models.two_link import TwoLinkParams

    p = TwoLinkParams()
    m, a1, ac, inertia = p.m2, p.a1, p.ac2, p.I2
    c = math.sqrt((p.I1 + m * a1 ** 2) * inertia) / (m * a1 * ac)
    assert singular_q2(axis_reading(p)) == pytest.approx(math.acos(c), abs=1e-6)
    assert singular_q2(p) is None
    assert case_study(axis_reading(p), 1.0, 11.0)["diverged"] > 10.0
    for params, d in ((p, 1.0), (p, 8.0), (axis_reading(p), 8.0)):
        assert case_study(params, d, 11.0)["diverged"] is None


def test_a_device_runs_in_realtime_and_says_what_the_chain_kept(tmp_path):
    """`demo rig --realtime`: the rig's graph as deployed (scripts/dlr_graph.sh, its own
    processes), then its summary from the recording with the readings a second and the
    supervisor's verdict. How many readings this machine keeps is not asserted (its
    load decides); that the run ends, every process with it, and says so is."""
    import sys

    from graph_helpers import run_to_end

    out = tmp_path / "rig"
    result = run_to_end([sys.executable, "-m", "ubhand_bringup.device_demo", "rig",
                         "--realtime", "--duration", "20", "--out", str(out)],
                        timeout=300, cwd=ROOT)
    assert result.returncode in (0, 1), result.stderr[-3000:]   # 1: the supervisor faulted
    assert "tendon-sheath rig, realtime (rig)" in result.stdout
    assert re.search(r"realtime +\d+ readings a second \(1000 asked\)", result.stdout)
    assert "supervisor" in result.stdout and (out / "metadata.yaml").is_file()


def test_realtime_is_refused_in_one_line_where_it_does_not_apply(capfd, monkeypatch):
    from ubhand_bringup.device_demo import main as demo

    monkeypatch.chdir(ROOT)
    for device in ("two_link", "glove", "identification"):
        assert demo([device, "--realtime"]) == 2
        err = capfd.readouterr().err
        assert err.count("\n") == 1 and f"demo {device} --realtime:" in err
