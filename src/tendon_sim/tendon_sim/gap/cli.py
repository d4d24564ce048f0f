"""``sim2real diagnose TRAIN --holdout TEST --model NAME [--params FILE] [--out DIR]``.

TRAIN and TEST are CSV experiment tables (see :mod:`tendon_sim.gap.data`). Writes
``DIR/diagnosis.json`` and prints a short verdict; progress goes to stderr. A bad file or
option exits with status 2 and one message naming the file, row or column and the fix;
nothing is written then.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from ubhand_description.core.validation import ConfigError

from .data import DataError, load_csv
from .diagnose import diagnose
from .models import resolve_model


def _columns(text: str) -> dict:
    mapping = {}
    for item in filter(None, text.split(",")):
        name, sep, column = item.partition("=")
        if not sep or not name or not column:
            raise ConfigError(f"--columns {text!r}: expected name=column pairs separated by "
                              f"commas, e.g. q=position,u=torque,t=time.")
        mapping[name.strip()] = column.strip()
    return mapping


def _params(path: str | None, model_name: str) -> dict:
    if path is None:
        return {}
    source = Path(path)
    if not source.is_file():
        raise ConfigError(f"--params {path}: file not found.")
    data = yaml.safe_load(source.read_text(encoding="utf-8")) or {}
    unknown = sorted(set(data) - {"model", "params", "controller"})
    if unknown:
        raise ConfigError(f"--params {path}: unknown key(s) {unknown}; allowed: model, params, "
                          f"controller.")
    if data.get("model", model_name) != model_name:
        raise ConfigError(f"--params {path}: written for model {data['model']!r}, not "
                          f"{model_name!r}.")
    if data.get("controller"):
        raise ConfigError(f"--params {path}: closed-loop replay ('controller') is not "
                          f"available yet; remove it to diagnose in multiple-shooting replay.")
    return dict(data.get("params") or {})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="sim2real", description="Sim-to-real gap diagnosis.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("diagnose", help="diagnose TRAIN against its nominal model")
    run.add_argument("train")
    run.add_argument("--holdout", required=True)
    run.add_argument("--model", required=True)
    run.add_argument("--params", default=None, help="YAML {model, params: {...}}")
    run.add_argument("--out", default="diagnosis", help="output folder (default: %(default)s)")
    run.add_argument("--columns", default="", help="name=column pairs for the tables' headers")
    run.add_argument("--horizon", type=float, default=0.5,
                     help="multiple-shooting horizon [s] (default: %(default)s)")
    args = parser.parse_args(argv)
    try:
        model = resolve_model(args.model)
        model = model.with_params(_params(args.params, model.name), f"--params {args.params}")
        columns = _columns(args.columns)
        names = [*model.inputs, *model.outputs]
        rates = [f"{name}_dot" for name in model.outputs]
        train = load_csv(args.train, names, columns, optional=rates)
        holdout = load_csv(args.holdout, names, columns, optional=rates)
    except (ConfigError, DataError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = diagnose(model, train, holdout, args.horizon,
                      progress=lambda message: print(message, file=sys.stderr))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "diagnosis.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    verdict = result["verdict"]
    nominal = ", ".join(f"{k} {v:.3f}" for k, v in result["nominal"]["holdout_nrmse"].items())
    print(f"nominal holdout NRMSE: {nominal}")
    if verdict["effect"] == "none":
        print("verdict: none (no candidate closes enough of the holdout gap)")
    else:
        print(f"verdict: {verdict['effect']} at {verdict['location']}, closes "
              f"{100 * verdict['gap_closed']:.0f} % of the holdout gap")
    print(f"written: {out / 'diagnosis.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
