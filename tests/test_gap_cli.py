"""sim2real on the project's own recordings (MCAP), closed-loop replay from --params, the
report it writes, and the benchmark's summary."""
import html
import json
import math
import re
import shutil
import subprocess

import matplotlib
import numpy as np
import pytest
import yaml
from mcap_ros2.writer import Writer

from supervisor.core.msg_definitions import full_definition
from tendon_sim.gap import cli
from tendon_sim.gap.benchmark import summarize
from tendon_sim.gap.data import DataError, load_mcap
from tendon_sim.gap.models import DRIVE
from tendon_sim.gap.report import verdict_in_words

matplotlib.use("Agg")
from matplotlib import pyplot as plt  # noqa: E402

DT = 1e-3


def _write_recording(path, t, positions, efforts):
    """/motor_states (positions by name) and /motor_command (efforts by name), stamped
    with t, as the recorder writes them."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef("sensor_msgs/msg/JointState",
                                        full_definition("sensor_msgs/msg/JointState"))
        for i, stamp in enumerate(t):
            header = {"stamp": {"sec": int(stamp), "nanosec": int(round((stamp % 1) * 1e9))},
                      "frame_id": ""}
            for topic, field, values in (("/motor_states", "position", positions),
                                         ("/motor_command", "effort", efforts)):
                if values is None or (topic == "/motor_command" and i % 2):
                    continue                   # commands every other sample: held between
                message = {"header": header, "name": list(values), "position": [],
                           "velocity": [], "effort": []}
                message[field] = [float(v[i]) for v in values.values()]
                writer.write_message(topic, schema, message, log_time=int(stamp * 1e9),
                                     publish_time=int(stamp * 1e9))
        writer.finish()


def test_a_recording_is_read_by_topic_field_and_name_with_commands_held(tmp_path):
    t = 10.0 + np.arange(50) * DT
    path = tmp_path / "run.mcap"
    _write_recording(path, t, {"theta": np.sin(t), "alpha": np.cos(t)},
                     {"alpha": np.arange(50.0)})
    run = load_mcap(path, ["theta", "tau"], {"theta": "/motor_states.position.theta",
                                             "tau": "/motor_command.effort.alpha"})
    assert run.t[0] == 0.0 and run.dt == pytest.approx(DT)
    assert run.signals["theta"] == pytest.approx(np.sin(t), abs=1e-12)
    # Commands came at even samples only: an odd sample holds the one before it.
    assert run.signals["tau"][:4] == pytest.approx([0.0, 0.0, 2.0, 2.0])
    with pytest.raises(DataError, match="'beta'.*never in the recording.*--columns"):
        load_mcap(path, ["theta", "beta"], {"theta": "/motor_states.position.theta",
                                            "beta": "/motor_states.position.beta"})
    with pytest.raises(DataError, match="no source for signal 'u'"):
        load_mcap(path, ["theta", "u"], {"theta": "/motor_states.position.theta"})


def _drive_run(seed, seconds=6.0, friction=0.15):
    """The drive under a PD loop tracking a random reference; returns the table's
    columns (the torque the loop applied is recorded too)."""
    p = DRIVE.with_params({"J": 0.0626, "F_v": 0.047, "m_g": 1.0}, "test").params
    rng = np.random.default_rng(seed)
    n = int(seconds / DT)
    knots = rng.uniform(-1.0, 1.0, size=n // 400 + 2)
    reference = np.interp(np.arange(n), np.arange(len(knots)) * 400, knots)
    q = qd = 0.0
    rows = []
    previous = 0.0
    for i in range(n):
        error = reference[i] - q
        u = min(max(8.0 * error + 0.4 * -(q - previous) / DT, -2.0), 2.0)
        previous = q
        rows.append((i * DT, reference[i], u, q))
        for _ in range(4):
            acc = (u - p.F_v * qd - p.m_g * math.sin(q) - friction * math.tanh(qd / 0.01)) / p.J
            qd += acc * DT / 4
            q += qd * DT / 4
    return rows


@pytest.fixture(scope="module")
def closed_loop_diagnosis(tmp_path_factory):
    """``sim2real diagnose`` of two closed-loop drive runs with a Coulomb friction of
    0.15 N m (:func:`_drive_run`), the PID declared in ``--params``: its output folder."""
    tmp_path = tmp_path_factory.mktemp("closed_loop")
    for name, seed in (("train", 1), ("test", 2)):
        rows = _drive_run(seed)
        (tmp_path / f"{name}.csv").write_text(
            "t,r,u,q\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows))
    params = tmp_path / "p.yaml"
    params.write_text("model: drive\nparams: {J: 0.0626, F_v: 0.047, m_g: 1.0}\n"
                      "controller: {type: pid, reference: r, measured: q, output: u, kp: 8.0,"
                      " kd: 0.4, u_min: -2.0, u_max: 2.0}\n")
    out = tmp_path / "out"
    assert cli.main(["diagnose", str(tmp_path / "train.csv"), "--holdout",
                     str(tmp_path / "test.csv"), "--model", "drive", "--params", str(params),
                     "--out", str(out), "--export", str(out / "corrected.yaml")]) == 0
    return out


def test_the_exported_model_as_params_leaves_nothing_to_find(closed_loop_diagnosis, tmp_path):
    """The corrected model (the nominal, its controller, the friction found) given back
    as ``--params``: the same runs now have no effect left to name."""
    corrected = closed_loop_diagnosis / "corrected.yaml"
    document = yaml.safe_load(corrected.read_text())
    assert [e["effect"] for e in document["effects"]] == ["coulomb_friction"]
    assert document["controller"]["kp"] == 8.0
    runs = closed_loop_diagnosis.parent
    assert cli.main(["diagnose", str(runs / "train.csv"), "--holdout", str(runs / "test.csv"),
                     "--model", "drive", "--params", str(corrected),
                     "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "diagnosis.json").read_text())
    assert again["replay"]["method"] == "closed_loop"
    assert again["verdict"]["effect"] == "none", again["candidates"][:3]


def test_closed_loop_replay_from_the_params_file_names_the_friction(closed_loop_diagnosis):
    result = json.loads((closed_loop_diagnosis / "diagnosis.json").read_text())
    assert result["replay"]["method"] == "closed_loop"
    assert (result["verdict"]["effect"], result["verdict"]["location"]) == (
        "coulomb_friction", "joint")
    assert abs(result["verdict"]["params"]["F_c"] / 0.15 - 1) < 0.10


def test_the_report_leads_with_the_verdict_in_words_with_units(closed_loop_diagnosis):
    for name in ("report.html", "gap.png", "overlay.png", "residuals.png", "hysteresis.png",
                 "ranking.png"):
        assert (closed_loop_diagnosis / name).stat().st_size > 1000
    page = (closed_loop_diagnosis / "report.html").read_text()
    lead = re.search(r'<p class="verdict">(.*?)</p>', page, re.S)
    assert lead and page.index(lead.group(0)) < page.index("<img"), "the verdict comes first"
    words = html.unescape(lead.group(1))
    size = re.search(r"Coulomb friction at joint \(F_c = ([0-9.]+) N m", words)
    assert size and abs(float(size.group(1)) / 0.15 - 1) < 0.10, words
    closed = re.search(r"closes (\d+) % of the gap on HOLDOUT", words)
    result = json.loads((closed_loop_diagnosis / "diagnosis.json").read_text())
    assert closed and int(closed.group(1)) == round(100 * result["verdict"]["gap_closed"])
    assert "misses the measured outputs and commands by" in words    # closed loop scores both
    assert '{"method"' not in page and "multiple_shooting" not in page    # no raw JSON
    assert page.count("data:image/png;base64,") == 5


def test_a_verdict_of_two_effects_names_both_with_units_in_the_order_found():
    effects = [{"effect": "coulomb_friction", "location": "link", "params": {"F_c": 0.02},
                "selection_gap_closed": 0.45, "gap_closed": 0.44},
               {"effect": "time_delay", "location": "tau_alpha", "params": {"delay": 0.004},
                "selection_gap_closed": 0.93, "gap_closed": 0.91}]
    result = {"model": "dlr_joint", "nominal": {"holdout_nrmse": {"theta": 0.2, "alpha": 0.2}},
              "verdict": {"effect": "coulomb_friction", "location": "link",
                          "params": {"F_c": 0.02}, "effects": effects, "gap_closed": 0.9,
                          "selection_gap_closed": 0.93, "confirmed": True,
                          "confidence": 0.9, "confident": True}}
    words = verdict_in_words(result)
    assert words.startswith("Coulomb friction at link (F_c = 0.02 N m) together with time "
                            "delay at tau_alpha (delay = 0.004 s) close 90 %"), words
    assert "45 %, then 93 %" in words
    # 0.2 of the spread before, a tenth of it left after 90 % closed
    assert "20 % of their spread" in words and "2 % with these effects" in words


def test_a_confidence_just_under_its_threshold_does_not_read_as_on_it():
    """159 of 200 resamplings are 79.5 %, under the 80 % a confident verdict needs: the
    summary and the report must not print it as 80 % beside "low: below 80 %"."""
    verdict = {"effect": "none", "location": "", "reason": "no gap", "gap_closed": 0.0,
               "selection_gap_closed": 0.0, "confidence": 159 / 200, "confident": False}
    result = {"model": "drive", "verdict": verdict,
              "nominal": {"holdout_nrmse": {"q": 0.001}},
              "replay": {"valid": True, "method": "multiple_shooting"}}
    line = next(l for l in cli.summary(result).splitlines() if l.startswith("confidence"))
    assert line.startswith("confidence: 79.5 % of 200") and "low: below 80 %" in line
    assert "Confidence 79.5 %" in verdict_in_words(result)


def _network_namespace_allowed() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(
        ["unshare", "-n", "true"], capture_output=True).returncode == 0


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Debian's chromium is not installed (apt-get install chromium)")
@pytest.mark.skipif(not _network_namespace_allowed(),
                    reason="no network namespace for the browser (unshare -n is refused)")
def test_the_report_renders_in_a_real_browser(closed_loop_diagnosis, tmp_path):
    """Headless Chromium draws the page: a screenshot that is not blank, as tall as the
    window, with the verdict's red border and the plots' colours on it."""
    shot = tmp_path / "report.png"
    # The page is self-contained. The browser's own traffic (its updater, name lookups,
    # the route to a gateway) must not leave the machine, and flags alone did not keep
    # every packet in: it runs in a network namespace of its own, with no way out.
    subprocess.run(["unshare", "-n", "chromium", "--headless", "--no-sandbox", "--disable-gpu",
                    "--hide-scrollbars", "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", f"--user-data-dir={tmp_path / 'profile'}",
                    f"--screenshot={shot}", "--window-size=1100,1400",
                    (closed_loop_diagnosis / "report.html").as_uri()],
                   check=True, capture_output=True, timeout=120)
    image = plt.imread(shot)[..., :3]
    assert image.shape[:2] == (1400, 1100)
    assert image.std() > 0.05, "a blank page"
    red = (image[..., 0] > 0.7) & (image[..., 1] < 0.3) & (image[..., 2] < 0.3)
    assert red.sum() > 500, "the verdict's border and the plots are not on the page"


def test_a_controller_with_an_unknown_key_is_refused_and_nothing_written(tmp_path, capsys):
    good = tmp_path / "good.csv"
    good.write_text("t,r,u,q\n" + "\n".join(f"{i * 0.01},0,0,0" for i in range(50)))
    params = tmp_path / "p.yaml"
    params.write_text("model: drive\ncontroller: {type: pid, reference: r, measured: q, "
                      "output: u, kp: 1.0, gain: 2.0}\n")
    out = tmp_path / "out"
    assert cli.main(["diagnose", str(good), "--holdout", str(good), "--model", "drive",
                     "--params", str(params), "--out", str(out)]) == 2
    assert "gain" in capsys.readouterr().err and not out.exists()


def test_the_benchmark_summary_counts_what_was_named():
    def case(truth, verdict, gap, error=None):
        return {"truth": {"effect": truth}, "verdict": {"effect": verdict, "gap_closed": gap},
                "correct": truth == verdict, "param_error": error}

    cases = [case("coulomb_friction", "coulomb_friction", 0.9, 0.02),
             case("saturation", "coulomb_friction", 0.5), case("none", "none", 0.0),
             case("none", "offset", 0.2)]
    s = summarize(cases)
    assert s["top1_accuracy"] == 0.5 and s["false_alarm_rate"] == 0.5
    assert s["mean_holdout_gap_closed"] == pytest.approx(0.45)
    assert s["confusion"]["saturation"]["coulomb_friction"] == 1
    assert s["median_param_error"] == pytest.approx(0.02)
    assert s["no_valid_replay_share"] == 0.0
    # Without a valid replay nothing is named: a miss, never a false alarm.
    s = summarize(cases + [case("none", "no_valid_replay", 0.0),
                           case("offset", "no_valid_replay", 0.0)])
    assert s["false_alarm_rate"] == pytest.approx(1 / 3) and s["top1_accuracy"] == 1 / 3
    assert s["no_valid_replay_share"] == pytest.approx(2 / 6)
    assert s["wrong_sign_cases"] == 0 and s["wrong_sign_refused"] is None
    # A case read with a wrong sign is right only when refused, and counts apart.
    wrong = [case("no_valid_replay", "no_valid_replay", 0.0),
             case("no_valid_replay", "stiction", 0.4)]
    s = summarize(cases + wrong)
    assert s["cases"] == 4 and s["top1_accuracy"] == 0.5
    assert s["wrong_sign_cases"] == 2 and s["wrong_sign_refused"] == 0.5
    assert s["confusion"]["no_valid_replay"]["stiction"] == 1


def test_a_benchmark_case_read_with_a_wrong_sign_is_refused_not_diagnosed():
    """A pendulum case with one of its signals read the other way round: the diagnosis
    names no effect, whatever the case was drawn with, and that is its right answer."""
    from tendon_sim.gap.benchmark import run_case
    from tendon_sim.gap.models import MODELS

    result = run_case("pendulum", 7, wrong_sign=True)
    model = MODELS["pendulum"]
    assert result["truth"]["effect"] == "no_valid_replay"
    assert result["truth"]["location"] in (*model.inputs, *model.outputs)
    assert result["verdict"]["effect"] == "no_valid_replay" and result["correct"]


def test_a_benchmark_case_of_an_arm_balanced_upright_is_refused_not_diagnosed():
    """An arm held upright by a loop the diagnosis is not told of: an open-loop replay of
    its recorded commands falls over (its unstable mode grows e^6 or more within the
    shortest segment), so whatever effect the case was drawn with, no valid replay is
    the right answer, and the summary counts it apart from a wrong sign."""
    from tendon_sim.gap.benchmark import UNSTABLE_RATES, run_case

    result = run_case("upright", 170003)
    truth = result["truth"]
    assert truth["effect"] == "no_valid_replay" and "drawn_with" in truth
    assert UNSTABLE_RATES[0] <= truth["unstable_rate"] <= UNSTABLE_RATES[1]
    assert result["verdict"]["effect"] == "no_valid_replay" and result["correct"]
    s = summarize([result])
    assert s["unstable_cases"] == 1 and s["unstable_refused"] == 1.0
    assert s["wrong_sign_cases"] == 0


def test_the_upright_arms_runs_are_not_the_replays_own_arithmetic():
    """A simulated run replayed open loop from its exact commands repeats the run's
    arithmetic, and an upright arm then tracks for seconds, as no real one does; the
    benchmark's torque noise (unrecorded, under 1 % of the commands' spread) is what a
    real actuator adds, and with it the replay leaves the record by more than its
    spread."""
    from tendon_sim.gap.benchmark import _measured, _template, _upright
    from tendon_sim.gap.diagnose import normalised_residual
    from tendon_sim.gap.replay import replay

    rng = np.random.default_rng(5)
    scenario, rate = _upright(rng)
    template = _template(scenario, rng, spacing=0.2)
    run = _measured(scenario, template, None, None, rng, scenario.controller)
    assert np.abs(run.signals["q"]).max() < 0.5                       # balanced
    assert scenario.process_noise[0] < 1e-2 * np.ptp(run.signals["u"])
    with np.errstate(all="ignore"):
        replayed = replay(scenario.model, run, "open_loop")
        nrmse = np.sqrt(np.nanmean(normalised_residual(scenario.model, run, replayed) ** 2))
    assert not np.all(np.isfinite(replayed)) or nrmse > 3.0, nrmse


def test_a_benchmark_asked_for_nonsense_says_which_flag_and_runs_nothing(tmp_path, capsys):
    out = tmp_path / "bench"
    assert cli.main(["benchmark", "--unstable", "-1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == "error: --unstable -1: expected at least 0.\n"       # only what is wrong
    assert cli.main(["benchmark", "--models", "drive", "rocket", "--cases", "0",
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--models rocket: unknown (known: axis dlr_joint drive" in err
    assert "--cases 0: expected at least 1" in err and "--pairs" not in err
    assert not out.exists()
