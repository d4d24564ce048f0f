"""``sim2real diagnose TRAIN --holdout TEST --model NAME [--params FILE] [--out DIR]``,
``sim2real benchmark --cases N --seed S [--models ...]``, ``sim2real models [NAME ...]``
(each model's signals, parameters and conventions) and ``sim2real init --model NAME
[--out FILE]`` (a nominal ``--params`` file to fill in).

TRAIN and TEST are CSV experiment tables (:func:`tendon_sim.gap.data.load_csv`) or MCAP
recordings of the project's recorder (:func:`tendon_sim.gap.data.load_mcap`). Diagnose
writes ``DIR/diagnosis.json``, ``DIR/report.html`` and the plots as PNG, and prints a
short verdict; progress goes to stderr. A bad file or option exits with status 2 and one
message naming the file, row or column and the fix; nothing is written then.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from ubhand_description.core.validation import ConfigError

from .benchmark import SCENARIOS, benchmark
from .data import DataError, load_csv, load_mcap
from .descriptions import describe, nominal_yaml, unused_params
from .export import exported, fixed_effects, read_document, write_export
from .diagnose import (CONFIDENCE, HORIZONS, MIN_GAP_CLOSED, NO_VALID_REPLAY, RESAMPLES,
                       diagnose)
from .models import MODELS, resolve_model
from .recorded import recorded_controller
from .replay import METHODS, controller_from_mapping
from .report import confidence_percent, write_diagnosis


def _columns(text: str) -> dict:
    mapping = {}
    for item in filter(None, text.split(",")):
        name, sep, column = item.partition("=")
        if not sep or not name or not column:
            raise ConfigError(f"--columns {text!r}: expected name=column pairs separated by "
                              f"commas, e.g. q=position,u=torque,t=time (CSV) or "
                              f"q=/motor_states.position.theta (MCAP).")
        mapping[name.strip()] = column.strip()
    return mapping


def _params(path: str | None, model_name: str) -> tuple[dict, dict | None, dict]:
    """``--params``: the nominal parameters, the controller mapping, and the whole
    document (a corrected model's effects, :mod:`.export`)."""
    if path is None:
        return {}, None, {}
    data = read_document(path, f"--params {path}")
    if data.get("model", model_name) != model_name:
        raise ConfigError(f"--params {path}: written for model {data['model']!r}, not "
                          f"{model_name!r}.")
    return dict(data.get("params") or {}), data.get("controller") or None, data


def _is_recording(path: str) -> bool:
    return path.endswith(".mcap") or Path(path).is_dir()


def _load(path: str, model, columns: dict, extra: list[str]):
    names = [*model.inputs, *model.outputs, *extra]
    rates = [f"{name}_dot" for name in model.outputs]
    if _is_recording(path):
        sources = {**getattr(model, "recording", {}), **columns}
        return load_mcap(path, names, sources, optional=[r for r in rates if r in sources])
    return load_csv(path, names, columns, optional=rates)


def _diagnose(args) -> int:
    try:
        model = resolve_model(args.model)
        overrides, controller_map, document = _params(args.params, model.name)
        model = model.with_params(overrides, f"--params {args.params}")
        model = dataclasses.replace(model, fixed=fixed_effects(model, document,
                                                               f"--params {args.params}"))
        for name in sorted(set(overrides) & set(unused_params(model))):
            print(f"warning: --params {args.params}: {name} does not enter the {model.name} "
                  f"model's dynamics; its value changes nothing (sim2real models "
                  f"{model.name} lists what each parameter does).", file=sys.stderr)
        columns = _columns(args.columns)
        if controller_map == {"type": "recorded"}:
            if not all(_is_recording(path) for path in (args.train, args.holdout)):
                raise ConfigError(f"--params {args.params}: controller: {{type: recorded}} "
                                  f"replays the controller a recording of the graph was "
                                  f"made with; TRAIN and --holdout must be recordings "
                                  f"(.mcap or bag folders). Fix: declare the controller.")
            controller_map, set_points = recorded_controller(model, args.train, args.holdout)
            columns = {**set_points, **columns}
        controller = (controller_from_mapping(controller_map, model,
                                              f"--params {args.params}")
                      if controller_map else None)
        extra = [name for name in (controller.reads if controller else ())
                 if name not in (*model.inputs, *model.outputs)]
        train = _load(args.train, model, columns, extra)
        holdout = _load(args.holdout, model, columns, extra)
        if Path(args.train).resolve() == Path(args.holdout).resolve():
            raise ConfigError(f"TRAIN and --holdout are the same file ({args.train}): the "
                              f"verdict would be checked on the run it was chosen on. Fix: "
                              f"give another run as --holdout.")
        if args.horizon is not None and not args.horizon > 0.0:
            raise ConfigError(f"--horizon {args.horizon}: expected a positive number of "
                              f"seconds, or leave it out to have it chosen.")
        if args.jobs < 1:
            raise ConfigError(f"--jobs {args.jobs}: expected at least 1 process.")
        if args.replay == "closed_loop" and controller is None:
            raise ConfigError("--replay closed_loop needs a controller in --params.")
    except (ConfigError, DataError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    series = {}
    result = diagnose(model, train, holdout, args.horizon,
                      progress=lambda message: print(message, file=sys.stderr),
                      method=args.replay, controller=controller, series=series,
                      jobs=args.jobs)
    written = write_diagnosis(result, series, Path(args.out))
    refused = result["verdict"]["effect"] == NO_VALID_REPLAY
    if args.export and not refused:
        written.append(write_export(exported(result, model, controller_map),
                                    Path(args.export)))
    if refused:
        print(f"no valid replay: {result['verdict']['reason']}; no verdict"
              + (" and nothing exported" if args.export else "") + ". Fix: check the "
              f"signals' conventions (sim2real models {model.name}), or give a shorter "
              f"--horizon.")
    else:
        print(summary(result))
    print("written: " + ", ".join(str(p) for p in written))
    return 3 if refused else 0


def summary(result: dict) -> str:
    """The short verdict the command prints."""
    verdict = result["verdict"]
    nominal = ", ".join(f"{k} {v:.3f}" for k, v in result["nominal"]["holdout_nrmse"].items())
    lines = [f"nominal holdout NRMSE: {nominal} (replay: {result['replay']['method']})"]
    if verdict["effect"] == "none":
        lines.append(f"verdict: none ({verdict['reason']}; judged on the validation part "
                     f"of TRAIN, which no candidate was fitted on)")
    else:
        named = [f"{e['effect']} at {e['location']} ("
                 + ", ".join(f"{k} = {v:.4g}" for k, v in e["params"].items()) + ")"
                 for e in verdict["effects"]]
        lines.append(f"verdict: {' + '.join(named)}, "
                     f"closes {100 * verdict['gap_closed']:.0f} % of the holdout gap "
                     f"(chosen on TRAIN's validation part, where it closed "
                     f"{100 * verdict['selection_gap_closed']:.0f} %); "
                     f"block: {result['localization']['block']}")
        if len(named) > 1:
            lines.append("one by one (validation, holdout, each with those before it): "
                         + "; ".join(f"{e['effect']} {100 * e['selection_gap_closed']:.0f} "
                                     f"%, {100 * e['gap_closed']:.0f} %"
                                     for e in verdict["effects"]))
        if not verdict["confirmed"]:
            lines.append("not confirmed: on the holdout it closes less than "
                         f"{100 * MIN_GAP_CLOSED:.0f} % of the gap; TRAIN and the holdout "
                         "disagree on this effect (another effect, or several, or a run "
                         "the model does not replay)")
    lines.append(f"confidence: {confidence_percent(verdict['confidence'])} % of {RESAMPLES} "
                 f"resamplings of TRAIN's validation blocks choose this verdict"
                 + ("" if verdict["confident"] else
                    f" (low: below {100 * CONFIDENCE:.0f} %; more or longer runs, or another "
                    f"effect too, would tell)"))
    return "\n".join(lines)


def _benchmark(args) -> int:
    unknown = sorted(set(args.models) - set(SCENARIOS))
    problems = ([f"--models {' '.join(unknown)}: unknown (known: {' '.join(sorted(SCENARIOS))})"]
                if unknown else [])
    problems += [f"{flag} {value}: expected at least {least}"
                 for flag, value, least in (("--cases", args.cases, 1), ("--pairs", args.pairs, 0),
                                            ("--unstable", args.unstable, 0))
                 if value < least]
    if problems:
        print("error: " + "; ".join(problems) + ".", file=sys.stderr)
        return 2
    command = (f"sim2real benchmark --cases {args.cases} --seed {args.seed} --models "
               f"{' '.join(args.models)}" + (f" --pairs {args.pairs}" if args.pairs else "")
               + (f" --unstable {args.unstable}" if args.unstable else ""))
    result = benchmark(args.cases, args.seed, tuple(args.models), args.jobs,
                       progress=lambda message: print(message, file=sys.stderr),
                       pairs=args.pairs, unstable=args.unstable)
    result["command"] = command
    s = result["summary"]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmark.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    labels = list(s["confusion"])
    width = max(len(label) for label in labels) + 1
    print(f"$ {command}")
    print("confusion (rows: truth, columns: verdict)")
    print(" " * width + " ".join(f"{label[:6]:>6}" for label in labels))
    for truth in labels:
        print(f"{truth:<{width}}" + " ".join(f"{s['confusion'][truth][v]:>6}" for v in labels))
    error = s["median_param_error"]
    print(f"cases {s['cases']}: top-1 accuracy {100 * s['top1_accuracy']:.1f} %, false alarms "
          f"on none {100 * s['false_alarm_rate']:.1f} % of {s['none_cases']}, mean holdout gap "
          f"closed on single effects {s['mean_holdout_gap_closed']:.3f}, median parameter "
          f"error of the named effect {'-' if error is None else f'{100 * error:.1f} %'}, "
          f"no valid replay {100 * s['no_valid_replay_share']:.1f} % of the cases")
    if s["wrong_sign_cases"]:
        print(f"read with a wrong sign convention: {s['wrong_sign_cases']} cases, refused "
              f"(no valid replay, the right answer) {100 * s['wrong_sign_refused']:.1f} %")
    if s["unstable_cases"]:
        print(f"an unstable plant balanced by a loop not declared: {s['unstable_cases']} "
              f"cases, refused (no valid replay, the right answer) "
              f"{100 * s['unstable_refused']:.1f} %")
    if s["pair_cases"]:
        print(f"pairs of effects: {s['pair_cases']} cases, both found "
              f"{100 * s['pairs_both_found']:.1f} %, one of the two "
              f"{100 * s['pairs_one_found']:.1f} %, mean holdout gap closed (both found, "
              f"else 0) {s['pairs_mean_holdout_gap_closed']:.3f}")
    print(f"written: {out / 'benchmark.json'}")
    return 0


def _models(args) -> int:
    unknown = sorted(set(args.names) - set(MODELS))
    if unknown:
        print(f"error: unknown model(s) {unknown}; built-in models are {sorted(MODELS)}.",
              file=sys.stderr)
        return 2
    print("\n\n".join(describe(MODELS[name]) for name in args.names or MODELS))
    return 0


def _init(args) -> int:
    if args.model not in MODELS:
        print(f"error: --model {args.model}: unknown; built-in models are {sorted(MODELS)}.",
              file=sys.stderr)
        return 2
    text = nominal_yaml(MODELS[args.model])
    if args.out is None:
        print(text, end="")
        return 0
    out = Path(args.out)
    if out.exists():
        print(f"error: --out {out} exists; init never overwrites a file. Fix: give a new "
              f"name, or move it away.", file=sys.stderr)
        return 2
    out.write_text(text, encoding="utf-8")
    print(f"written: {out}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="sim2real", description="Sim-to-real gap diagnosis.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser(
        "diagnose", help="diagnose TRAIN against its nominal model",
        description="Replays TRAIN and HOLDOUT through the nominal model and looks for the "
                    "unmodelled effect that closes the gap. Each candidate effect is fitted "
                    "on TRAIN but for 30 % of it (0.5 s blocks spread over the run), the "
                    "verdict is the one that closes most of those blocks' gap, with up to "
                    "two more added one by one while each closes at least 10 % of the gap "
                    "left there (then all fitted together), and what they close of "
                    "HOLDOUT, another run that chose nothing, is the figure reported. "
                    "A nominal replay that diverges, misses an output by more "
                    "than three times its spread, moves one against the data or tracks it "
                    "far better with an input reversed is not vouched for: no verdict, exit "
                    "status 3. The models, their signals, units and conventions: sim2real "
                    "models; a nominal --params file to fill in: sim2real init --model NAME.")
    run.add_argument("train", help="CSV table or recorder MCAP: the run effects are fitted "
                                   "on and chosen on")
    run.add_argument("--holdout", required=True,
                     help="CSV table or recorder MCAP of another run: the verdict's figure")
    run.add_argument("--model", required=True,
                     help="nominal model: one of the built-in ones (" + ", ".join(MODELS)
                          + ") or package.module:attr of your own")
    run.add_argument("--params", default=None,
                     help="YAML {model, params: {...}, controller}, or a corrected model "
                          "written by --export (its effects are then part of the nominal); "
                          "controller: {type: recorded} replays a graph recording through "
                          "the joint control it was made with")
    run.add_argument("--export", default=None, metavar="FILE",
                     help="write the nominal plus the effects found as a corrected model: "
                          "the plant node's reality_file, and a --params for a new diagnosis")
    run.add_argument("--out", default="diagnosis", help="output folder (default: %(default)s)")
    run.add_argument("--columns", default="",
                     help="name=column pairs for CSV headers, name=/topic.field.joint for MCAP")
    run.add_argument("--horizon", type=float, default=None,
                     help="multiple-shooting horizon [s] (default: chosen among "
                          + ", ".join(f"{h:g}" for h in HORIZONS)
                          + " s: the longest whose nominal replay of TRAIN is vouched for "
                            "and whose error grows no faster than an unmodelled force's)")
    run.add_argument("--replay", default="auto", choices=("auto", *METHODS),
                     help="replay method (default: %(default)s: chosen from the data)")
    run.add_argument("--jobs", type=int, default=1,
                     help="processes the candidates are fitted in (default: %(default)s)")
    bench = commands.add_parser("benchmark", help="blind benchmark on simulated cases")
    bench.add_argument("--cases", type=int, default=40)
    bench.add_argument("--seed", type=int, default=1)
    bench.add_argument("--pairs", type=int, default=0,
                       help="cases with two effects at once, after the others (default: "
                            "%(default)s)")
    bench.add_argument("--unstable", type=int, default=0,
                       help="cases of an arm balanced upright by a loop the diagnosis is "
                            "not told of, whose only right answer is no valid replay, "
                            "after the others (default: %(default)s)")
    bench.add_argument("--models", nargs="+", default=["drive", "pendulum"])
    bench.add_argument("--jobs", type=int, default=2, help="processes (default: %(default)s)")
    bench.add_argument("--out", default="benchmark", help="output folder (default: %(default)s)")
    listing = commands.add_parser(
        "models", help="each model's signals, parameters and conventions",
        description="For each built-in model: its equations; every input and output with its "
                    "unit, sign and zero, and where the project's graph records it; every "
                    "parameter with its default and unit, marked * where parameter_mismatch "
                    "can tell it apart and 'unused' where the dynamics never read it.")
    listing.add_argument("names", nargs="*", help="models to describe (default: all)")
    init = commands.add_parser(
        "init", help="write a nominal --params file to fill in",
        description="Writes the model's default parameters as a --params YAML, each with its "
                    "unit and meaning as a comment.")
    init.add_argument("--model", required=True, help="one of " + ", ".join(MODELS))
    init.add_argument("--out", default=None,
                      help="file to write (never overwritten; default: standard output)")
    args = parser.parse_args(argv)
    return {"diagnose": _diagnose, "benchmark": _benchmark, "models": _models,
            "init": _init}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
