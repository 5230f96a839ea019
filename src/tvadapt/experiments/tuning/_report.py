"""A tune's summary.md and figures: the best gains, the convergence, and the side-by-side comparison."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..._paths import inside
from ...output._mpl import missing, pyplot
from ._objective import PENALTY


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _joint_cols(row: dict, name: str) -> str:
    vals = [row[k] for k in sorted(row) if k.startswith(f"{name}_joint") and row[k] is not None]
    return ", ".join(_fmt(v) for v in vals) or "-"


def single_summary(outcome, space, column: str, figures: list[str]) -> str:
    m = outcome.manifest
    b, row = outcome.best, outcome.best_row
    lines = [f"# tvadapt tune: {space.controller} on {space.base.get('name', 'scenario')}", "",
             f"Objective `{column}` ({m['definition']['objective']}), minimised by SciPy's differential evolution "
             f"(seed {m['definition']['seed']}): budget {m['definition']['budget']} trials = {m['generations']} generations "
             f"of {m['definition']['population']}; {m['distinct_runs']} distinct runs, {m['feasible_trials']} feasible trials.",
             "", "Feasible: the run finished, the estimates stayed in their projection sets, and every controlled joint's "
             "torque command stayed within the torque limit before saturation.", "",
             "## Best trial", "",
             f"- trial {b.index} (generation {b.generation + 1}), run id `{b.run_id}`: "
             f"**{column} = {_fmt(b.energy if b.feasible else row.get(column))}**"
             + ("" if b.feasible else f", **infeasible**: {b.why}"),
             f"- peak torque command per joint: {_joint_cols(row, 'peak_torque_command')} N m; "
             f"saturated fraction: {_joint_cols(row, 'saturated_fraction')}",
             f"- peak / RMS error after settling: {_joint_cols(row, 'peak_error_settled')} / {_joint_cols(row, 'rms_error_settled')} rad",
             f"- torque variation: {_joint_cols(row, 'torque_variation_per_s')} N m/s",
             "- `tvadapt run best.toml` reproduces it.", "",
             "| variable | scenario key | best | range | scale |", "|---|---|---|---|---|"]
    for v in space.vars:
        key = v.key + (f"[{v.index}]" if v.index is not None else "")
        lines.append(f"| {v.name} | `{key}` | {_fmt(b.values[v.name])} | [{_fmt(v.lo)}, {_fmt(v.hi)}] | {v.scale} |")
    lines.append("")
    for f in figures:
        lines += [f"![{Path(f).stem}](figures/{Path(f).name})", ""]
    return "\n".join(lines)


def single_figures(outcome, space, column: str, folder: Path, log) -> list[str]:
    if missing(log, "tune", "figures not drawn"):
        return []
    plt = pyplot()
    from ..._files import write_atomic
    folder.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4))
    _convergence(ax, outcome, space.controller, scatter=True)
    ax.set_ylabel(column)
    ax.set_title(f"{space.controller}: every trial and the best so far")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    path = inside(folder, "convergence.png")
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return [str(path)]


def _convergence(ax, outcome, label: str, scatter: bool) -> None:
    e = np.array([t.energy for t in outcome.trials])
    ok = np.array([t.feasible for t in outcome.trials])
    idx = np.arange(e.shape[0])
    if scatter:
        if ok.any():
            ax.scatter(idx[ok], e[ok], s=8, color="tab:blue", alpha=0.5, label="feasible trial")
    best = np.where(ok, e, np.inf)
    run = np.minimum.accumulate(best)
    fin = np.isfinite(run)
    if fin.any():
        ax.step(idx[fin], run[fin], where="post", lw=1.8, label=f"{label}: best feasible so far")
    if (~ok).any() and scatter:
        top = np.nanmax(e[ok]) if ok.any() else 1.0
        ax.scatter(idx[~ok], np.full((~ok).sum(), top * 1.5), s=8, marker="x", color="tab:red",
                   label=f"infeasible ({(~ok).sum()}), drawn at the top")
    if fin.any() or (scatter and ok.any()):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.grid(alpha=0.3, which="both")


def compare_summary(results: dict, scenario_name: str, column: str, objective: str, budget: int, figures: list[str]) -> str:
    lines = [f"# tvadapt tune: every controller with the same budget on {scenario_name}", "",
             f"Each controller was tuned by differential evolution with the same budget ({budget} trials), the same "
             f"objective `{column}` ({objective}), the same constraints and seed; its own folder holds its trials, "
             "summary and `best.toml`.", "",
             "| controller | best " + column + " | feasible | peak torque command (N m) | saturated fraction | trials (distinct runs) | folder |",
             "|---|---|---|---|---|---|---|"]
    for name, o in results.items():
        b, row, m = o.best, o.best_row, o.manifest
        val = b.energy if b.feasible else row.get(column)
        lines.append(f"| {name} | {_fmt(val)} | {_fmt(b.feasible)}{'' if b.feasible else ' (' + b.why + ')'} | "
                     f"{_joint_cols(row, 'peak_torque_command')} | {_joint_cols(row, 'saturated_fraction')} | "
                     f"{m['trials']} ({m['distinct_runs']}) | [{name}/]({name}/summary.md) |")
    lines.append("")
    for f in figures:
        lines += [f"![{Path(f).stem}](figures/{Path(f).name})", ""]
    return "\n".join(lines)


def compare_figures(results: dict, column: str, folder: Path, log) -> list[str]:
    if missing(log, "tune", "figures not drawn"):
        return []
    plt = pyplot()
    from ..._files import write_atomic
    folder.mkdir(parents=True, exist_ok=True)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    names = list(results)
    vals = [o.best.energy if o.best.feasible else np.nan for o in results.values()]
    a1.bar(range(len(names)), vals, color="tab:blue")  # an infeasible best (nan) draws no bar
    low = np.nanmin(vals) / 3 if np.isfinite(vals).any() else 0.5
    for i, v in enumerate(vals):
        a1.text(i, v if np.isfinite(v) else low, f"{v:.3g}" if np.isfinite(v) else "no feasible trial",
                ha="center", va="bottom", fontsize=8)
    a1.set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=8)
    fin = np.asarray(vals, float)[np.isfinite(vals)]
    if fin.size and fin.max() / fin.min() > 20:  # decades apart: log, with the bars' feet well below the smallest
        a1.set_yscale("log")
        a1.set_ylim(fin.min() / 5, fin.max() * 2)
    elif fin.size:  # within a factor 20: bars from zero, so their heights compare
        a1.set_ylim(0, fin.max() * 1.15)
    a1.set_ylabel(f"best feasible {column}")
    a1.set_title("tuned with the same budget")
    for name, o in results.items():
        _convergence(a2, o, name, scatter=False)
    a2.set_ylabel(column)
    a2.set_title("best feasible so far")
    if a2.get_legend_handles_labels()[0]:
        a2.legend(fontsize=7)
    fig.tight_layout()
    path = inside(folder, "compare.png")
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return [str(path)]


__all__ = ["single_summary", "single_figures", "compare_summary", "compare_figures", "PENALTY"]
