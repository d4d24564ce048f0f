"""The diagnosis report: ``report.html`` (self-contained, its plots inlined) and the
plots as PNG files beside it.

The page leads with the verdict in words (the effect, where it acts, its fitted size
with units, the gap on HOLDOUT before and after it, as a sentence and as a picture),
then the evidence (the holdout's outputs measured, replayed by the nominal model and
with the verdict's effect; the nominal residuals with the operating regimes shaded; the
residual against the output's rate, where a friction or a play shows as a loop or a
jump at zero rate; the candidates ranked, the validation figure that ranked them beside
the holdout figure that took no part), then the details as labelled tables.
"""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np

from .descriptions import effect_units
from .models import MODELS

REGIME_COLOURS = {"velocity_reversal": "#d62728", "low_speed": "#ff7f0e",
                  "high_load": "#9467bd", "slack": "#8c564b", "input_saturation": "#e377c2",
                  "steady_motion": None}


def _figures(result: dict, series: dict):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    t, outputs = series["t"], series["outputs"]
    measured, nominal, best = series["measured"], series["nominal"], series["best"]
    verdict = result["verdict"]["effect"]
    added = " + ".join(_words(e["effect"]) for e in result["verdict"].get("effects", []))
    shown = t <= t[0] + min(10.0, t[-1] - t[0])
    figures = {}

    fig, axes = plt.subplots(len(outputs), 1, figsize=(9, 2.4 * len(outputs)), sharex=True,
                             squeeze=False)
    for i, name in enumerate(outputs):
        ax = axes[i, 0]
        ax.plot(t[shown], measured[shown, i], "k", lw=1.2, label="measured")
        ax.plot(t[shown], nominal[shown, i], "C0", lw=0.9, label="nominal")
        if best is not None:
            ax.plot(t[shown], best[shown, i], "C3--", lw=0.9, label=f"with {added}")
        ax.set_ylabel(name)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t [s] (holdout)")
    figures["overlay"] = fig

    residual = (nominal - measured) / np.maximum(measured.std(axis=0), 1e-12)
    fig, axes = plt.subplots(len(outputs), 1, figsize=(9, 2.2 * len(outputs)), sharex=True,
                             squeeze=False)
    for i, name in enumerate(outputs):
        ax = axes[i, 0]
        ax.plot(t[shown], residual[shown, i], "C0", lw=0.8)
        for regime, mask in series["regimes"].items():
            colour = REGIME_COLOURS.get(regime)
            if colour is None:
                continue
            ax.fill_between(t[shown], 0, 1, where=mask[shown], color=colour, alpha=0.15,
                            transform=ax.get_xaxis_transform(), lw=0,
                            label=regime if i == 0 else None)
        ax.set_ylabel(f"{name} residual\n(normalised)")
    axes[0, 0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("t [s] (holdout)")
    figures["residuals"] = fig

    fig, axes = plt.subplots(1, len(outputs), figsize=(4.5 * len(outputs), 3.6), squeeze=False)
    for i, name in enumerate(outputs):
        ax = axes[0, i]
        ax.plot(series["rates"][:, i], residual[:, i], ".", ms=1.5, alpha=0.4)
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel(f"{name} rate")
        ax.set_ylabel(f"{name} residual (normalised)")
    figures["hysteresis"] = fig

    ranked = result["candidates"][:15]
    fig, ax = plt.subplots(figsize=(8, 0.42 * len(ranked) + 1.4))
    labels = [f"{_words(c['effect'])} at {c['location']}" + (" (at bound)" if c["at_bound"]
                                                               else "")
              + (" (negligible)" if c.get("negligible") else "") for c in ranked]
    rows = np.arange(len(ranked))[::-1]
    for offset, key, colour, label in ((0.2, "validation_gap_closed", "C0",
                                        "validation part of TRAIN (ranks them)"),
                                       (-0.2, "holdout_gap_closed", "C7",
                                        "HOLDOUT (reported, chooses nothing)")):
        values = [max(c[key], -0.2) if np.isfinite(c[key]) else -0.2 for c in ranked]
        ax.barh(rows + offset, values, height=0.38, color=colour, label=label)
    chosen = [i for i, c in enumerate(ranked) if (c["effect"], c["location"]) == (
        verdict, result["verdict"]["location"])]
    for i in chosen:
        ax.axhspan(rows[i] - 0.45, rows[i] + 0.45, color="C3", alpha=0.12, lw=0)
    ax.set_yticks(rows, labels, fontsize=7)
    ax.set_xlabel("share of the gap closed (1 = the replay matches the measurement)")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.legend(loc="lower right", fontsize=7)
    figures["ranking"] = fig

    before = np.array([result["nominal"]["holdout_nrmse"][name] for name in outputs])
    spread = np.maximum(measured.std(axis=0), 1e-12)
    bars = [("nominal model", before, "C0")]
    if best is not None:
        bars.append((f"with {added}", np.sqrt(np.mean(((best - measured) / spread) ** 2,
                                                      axis=0)), "C3"))
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(outputs) * len(bars) + 1.3))
    height = 0.8 / len(bars)
    for k, (label, values, colour) in enumerate(bars):
        ax.barh(np.arange(len(outputs))[::-1] + (0.4 - (k + 0.5) * height), values,
                height=height, color=colour, label=label)
    ax.set_yticks(np.arange(len(outputs))[::-1], outputs)
    ax.set_xlabel("HOLDOUT replay error, RMS / the output's standard deviation")
    ax.legend(loc="lower right", fontsize=8)
    figures["gap"] = fig
    for fig in figures.values():
        fig.tight_layout()
    return figures, plt


def write_diagnosis(result: dict, series: dict, out: Path) -> list[Path]:
    """Create ``out`` and write ``diagnosis.json``, the PNG plots and ``report.html``
    into it; return the paths written, the JSON first. Without a valid replay there is
    nothing to plot: the JSON alone, with the reason."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "diagnosis.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    if not result["replay"]["valid"]:
        return [out / "diagnosis.json"]
    return [out / "diagnosis.json", *write_report(result, series, out)]


def write_report(result: dict, series: dict, out: Path) -> list[Path]:
    """Write the PNG plots and ``report.html`` into ``out``; return the paths written."""
    figures, plt = _figures(result, series)
    written, inline = [], {}
    for name, fig in figures.items():
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=110)
        plt.close(fig)
        (out / f"{name}.png").write_bytes(buffer.getvalue())
        written.append(out / f"{name}.png")
        inline[name] = base64.b64encode(buffer.getvalue()).decode("ascii")
    page = _page(result, inline)
    (out / "report.html").write_text(page, encoding="utf-8")
    written.append(out / "report.html")
    return written


def _words(name: str) -> str:
    return name.replace("_", " ")


def _number(value: float) -> str:
    return f"{value:.4g}"


def _with_unit(value: float, unit: str) -> str:
    return f"{_number(value)} {unit}".strip()


def confidence_percent(share: float) -> str:
    """A confidence (a share of resamplings, in steps of 0.5 %) in percent as it must be
    read against its threshold: 0.795 is "79.5", not "80"."""
    return f"{round(100 * share, 1):g}"


def verdict_in_words(result: dict) -> str:
    """The verdict as sentences: the effect, where it acts, its fitted size with units,
    the gap on HOLDOUT before and after it, how it was chosen and how sure it is."""
    verdict = result["verdict"]
    if verdict["effect"] == "none":
        return (f"No unmodelled effect: {verdict['reason']}. Confidence "
                f"{confidence_percent(verdict['confidence'])} % (the share of resamplings "
                f"of the validation blocks that come to the same).")
    model = MODELS.get(result["model"])

    def named(effect: dict) -> str:
        units = effect_units(model, effect["effect"], effect["location"]) if model else {}
        size = ", ".join(f"{name} = {_with_unit(value, units.get(name, ''))}"
                         for name, value in effect["params"].items())
        return f"{_words(effect['effect'])} at {effect['location']} ({size})"

    effects = verdict["effects"]
    before = float(np.sqrt(np.mean(np.square(list(result["nominal"]["holdout_nrmse"].values())))))
    after = before * (1.0 - verdict["gap_closed"])
    # In closed loop the controller's commands are scored too (diagnose.ReplaySetup).
    scored = ("outputs and commands" if result.get("replay", {}).get("method") == "closed_loop"
              else "outputs")
    together = " together with ".join(named(e) for e in effects)
    text = (f"{together[0].upper()}{together[1:]} "
            f"close{'s' if len(effects) == 1 else ''} {100 * verdict['gap_closed']:.0f} % of "
            f"the gap on HOLDOUT: the replay "
            f"misses the measured {scored} by {100 * before:.3g} % of their spread (RMS over "
            f"their standard deviation) with the nominal model, {100 * after:.3g} % with "
            f"{'this effect' if len(effects) == 1 else 'these effects'}. "
            + ("It was" if len(effects) == 1 else "They were")
            + " chosen on TRAIN's validation part, where "
            + (f"it closes {100 * verdict['selection_gap_closed']:.0f} %"
               if len(effects) == 1 else
               "one after the other they close "
               + ", then ".join(f"{100 * e['selection_gap_closed']:.0f} %" for e in effects))
            + "; HOLDOUT took no part in the choice.")
    if not verdict["confirmed"]:
        text += " HOLDOUT does not bear it out (it closes under 10 % there)."
    text += (f" Confidence {confidence_percent(verdict['confidence'])} % (the share of "
             f"resamplings of the validation blocks that choose it)"
             + ("." if verdict["confident"] else ": low, treat it as a lead, not a finding."))
    return text


def _table(header: tuple[str, ...], rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(cell))}</td>" for cell in row)
                   + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _page(result: dict, inline: dict) -> str:
    model = MODELS.get(result["model"])

    def image(name: str, caption: str) -> str:
        return (f'<figure><img alt="{name}" src="data:image/png;base64,{inline[name]}">'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def parameters(c: dict) -> str:
        units = effect_units(model, c["effect"], c["location"]) if model else {}
        return ", ".join(f"{k} = {_with_unit(v, units.get(k, ''))}"
                         for k, v in c["params"].items())

    replay = result["replay"]
    replay_rows = [("method", _words(replay["method"])),
                   ("segment length (multiple shooting)",
                    f"{replay['horizon']} s" if replay["method"] == "multiple_shooting"
                    else "one segment, the whole run"),
                   ("state smoothing", f"{1e3 * replay['smoothing']:.0f} ms"),
                   ("joint rates from", "the recording's own rate columns"
                    if replay["rates"] == "table" else "the positions' derivative")]
    roles = result.get("roles", {})
    role_rows = [("fits", "TRAIN outside the validation blocks"),
                 ("chooses the verdict", f"TRAIN's validation part: "
                  f"{100 * roles.get('validation_share', 0.0):.0f} % of it, in blocks of "
                  f"{roles.get('validation_block', 0.0)} s"),
                 ("adds a further effect", f"TRAIN cross-validated: its blocks but the "
                  f"first dealt to {roles.get('folds', 0)} folds, each scored by a fit "
                  f"without it"),
                 ("reports the verdict's figure", "HOLDOUT, which took no part in any choice")]
    nominal_rows = [(name, _number(result["nominal"]["train_nrmse"][name]), _number(value))
                    for name, value in result["nominal"]["holdout_nrmse"].items()]
    where = result["localization"]
    candidate_rows = [
        (i, _words(c["effect"]), c["location"], f"{100 * c['train_gap_closed']:.1f} %",
         f"{100 * c['validation_gap_closed']:.1f} %", f"{100 * c['holdout_gap_closed']:.1f} %",
         parameters(c), ("at bound: " + ", ".join(c["at_bound"]) if c["at_bound"] else "")
         + (" negligible" if c.get("negligible") else ""))
        for i, c in enumerate(result["candidates"], start=1)]
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>sim2real diagnosis: {html.escape(result['model'])}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:auto;padding:0 1em;color:#222}}
.verdict{{font-size:1.15em;background:#f4f6fa;border-left:5px solid #c33;padding:.6em 1em}}
table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}
th{{background:#eee;text-align:left}}img{{max-width:100%}}figcaption{{font-size:13px;color:#555}}
</style></head><body>
<h1>Where the simulation departs from the {html.escape(result['model'])} recording</h1>
<p class="verdict">{html.escape(verdict_in_words(result))}</p>
{image("gap", "The gap on HOLDOUT, output by output: the nominal model's replay error "
              "and, where there is a verdict, the error with its effect added.")}
<h2>Evidence</h2>
{image("overlay", "HOLDOUT: measured, replayed by the nominal model and with the verdict.")}
{image("residuals", "The nominal replay's residual, normalised by each output's spread; "
                    "shaded: the operating regimes.")}
{image("hysteresis", "Residual against the output's rate: a friction or a play shows as a "
                     "loop or a jump at zero rate.")}
{image("ranking", "The candidates, best first: the validation figure ranked them; the "
                  "HOLDOUT figure is shown beside it and chose nothing. Shaded: the verdict.")}
<h2>Details</h2>
<h3>Data roles</h3>
{_table(("role", "data"), role_rows)}
<h3>Replay</h3>
{_table(("setting", "value"), replay_rows)}
<h3>Nominal replay error (RMS / the output's standard deviation)</h3>
{_table(("output", "TRAIN", "HOLDOUT"), nominal_rows)}
<h3>Where the gap lies (HOLDOUT, nominal model)</h3>
<p>Block of the chain: {html.escape(where['block'])}.</p>
{_table(("output", "share of the residual"),
        ((c["name"], f"{100 * c['share']:.1f} %") for c in where["channels"]))}
{_table(("regime", "share of the time", "share of the residual"),
        ((_words(r["name"]), f"{100 * r['time_share']:.1f} %",
          f"{100 * r['residual_share']:.1f} %") for r in where["regimes"]))}
<h3>Candidates, best first (share of the gap closed)</h3>
{_table(("#", "effect", "at", "fitted part of TRAIN", "validation part", "HOLDOUT",
         "parameters (fitted on TRAIN's fitted part)", "flags"), candidate_rows)}
</body></html>
"""
