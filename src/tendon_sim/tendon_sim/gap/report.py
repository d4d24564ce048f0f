"""The diagnosis report: ``report.html`` (self-contained, its plots inlined) and the
plots as PNG files beside it.

Plots: the holdout's outputs measured, replayed by the nominal model and with the
verdict's effect; the nominal residuals with the operating regimes shaded; the
residual against the output's rate (a friction or a play shows as a loop or a jump at
zero rate); the candidates' holdout gap closed, ranked.
"""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np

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
    shown = t <= t[0] + min(10.0, t[-1] - t[0])
    figures = {}

    fig, axes = plt.subplots(len(outputs), 1, figsize=(9, 2.4 * len(outputs)), sharex=True,
                             squeeze=False)
    for i, name in enumerate(outputs):
        ax = axes[i, 0]
        ax.plot(t[shown], measured[shown, i], "k", lw=1.2, label="measured")
        ax.plot(t[shown], nominal[shown, i], "C0", lw=0.9, label="nominal")
        if best is not None:
            ax.plot(t[shown], best[shown, i], "C3--", lw=0.9, label=f"with {verdict}")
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
    fig, ax = plt.subplots(figsize=(8, 0.3 * len(ranked) + 1.2))
    labels = [f"{c['effect']} @ {c['location']}" + (" (at bound)" if c["at_bound"] else "")
              + (" (negligible)" if c.get("negligible") else "") for c in ranked]
    values = [max(c["validation_gap_closed"], -0.2) if np.isfinite(c["validation_gap_closed"])
              else -0.2 for c in ranked]
    colours = ["C3" if c["effect"] == verdict and c["location"] == result["verdict"]["location"]
               else "C7" for c in ranked]
    ax.barh(range(len(ranked))[::-1], values, color=colours)
    ax.set_yticks(range(len(ranked))[::-1], labels, fontsize=7)
    ax.set_xlabel("validation gap closed (TRAIN's part not fitted on: what ranks them)")
    ax.axvline(0.0, color="k", lw=0.5)
    figures["ranking"] = fig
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
    verdict = result["verdict"]
    headline = (f"no unmodelled effect: {verdict['reason']}" if verdict["effect"] == "none" else
                f"{verdict['effect']} at {verdict['location']} closes "
                f"{100 * verdict['gap_closed']:.0f} % of the holdout gap (chosen on TRAIN's "
                f"validation part, {100 * verdict['selection_gap_closed']:.0f} % there)"
                + ("" if verdict["confirmed"] else "; not confirmed by the holdout")
                + f"; confidence {100 * verdict['confidence']:.0f} %"
                + ("" if verdict["confident"] else " (low)"))
    rows = "".join(
        f"<tr><td>{i}</td><td>{html.escape(c['effect'])}</td><td>{html.escape(c['location'])}"
        f"</td><td>{c['train_gap_closed']:.3f}</td><td>{c['validation_gap_closed']:.3f}</td>"
        f"<td>{c['holdout_gap_closed']:.3f}</td>"
        f"<td>{html.escape(json.dumps({k: round(v, 6) for k, v in c['params'].items()}))}</td>"
        f"<td>{'at bound ' + ', '.join(c['at_bound']) if c['at_bound'] else ''}"
        f"{' negligible' if c.get('negligible') else ''}</td></tr>"
        for i, c in enumerate(result["candidates"], start=1))
    regimes = "".join(f"<tr><td>{r['name']}</td><td>{r['time_share']:.3f}</td>"
                      f"<td>{r['residual_share']:.3f}</td></tr>"
                      for r in result["localization"]["regimes"])
    channels = "".join(f"<tr><td>{c['name']}</td><td>{c['share']:.3f}</td></tr>"
                       for c in result["localization"]["channels"])
    images = "".join(f'<h2>{name}</h2><img alt="{name}" src="data:image/png;base64,{data}">'
                     for name, data in inline.items())
    nominal = ", ".join(f"{k} {v:.4f}" for k, v in result["nominal"]["holdout_nrmse"].items())
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>sim2real diagnosis: {html.escape(result['model'])}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}
img{{max-width:100%}}</style></head><body>
<h1>sim2real diagnosis: model {html.escape(result['model'])}</h1>
<p><b>Verdict:</b> {html.escape(headline)}.</p>
<p>Nominal holdout NRMSE: {html.escape(nominal)}. Replay: {html.escape(json.dumps(result['replay']))}.
Block: {html.escape(result['localization']['block'])}.</p>
<h2>Where the gap lies</h2>
<table><tr><th>channel</th><th>share of residual</th></tr>{channels}</table>
<table><tr><th>regime</th><th>time share</th><th>residual share</th></tr>{regimes}</table>
<h2>Candidates, best first</h2>
<table><tr><th>#</th><th>effect</th><th>location</th><th>train gap closed</th>
<th>validation gap closed</th><th>holdout gap closed</th><th>parameters</th><th>flags</th></tr>{rows}</table>
{images}
</body></html>
"""
    (out / "report.html").write_text(page, encoding="utf-8")
    written.append(out / "report.html")
    return written
