"""Where the polynomial terms pay, measured: the Taylor law against equally tuned ablations, case by case.

``tvadapt separation --out DIR`` tunes, on each separation case (the built-in ``sep-*``
scenarios, each file's comment says what it tests; each tune starts from the hand-made gains the case carried
before the built-in file carried ``tvadapt design``'s designs, :func:`tvadapt.experiments.study.hand_made`, so that
docs/tuning.md's figures, measured from them, stay reproducible), the Taylor-polynomial law and the ablations
with the same budget, objective and seed (:func:`tvadapt.experiments.tuning.tune`), and reports the ratio of
their best feasible peak errors, ablation / Taylor: above 1 the Taylor law wins, 2 is the
issue's bar. The ablations: ``slotine-li-bias`` (Slotine-Li with a constant disturbance
estimate) and, where this version has it, ``slotine-li-bias-rate`` (one more integrator, no
intervals or resets), so an advantage can be told apart from having one more integrator.

Folder: ``DIR/separation.json`` (cases, budget, the best figures and ratios),
``DIR/summary.md``, ``DIR/figures/ratios.png``, and one tune-compare folder per case
(``DIR/<case>/``, the ``tvadapt tune`` layout; a rerun resumes each).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .._errors import ScenarioError
from .._files import write_text_atomic
from .._paths import inside
from ..controllers import _slotine_li, _taylor_adaptive
from ..output._mpl import missing, pyplot

SLOTINE_LI_BIAS = _slotine_li.SLOTINE_LI_BIAS.name
SLOTINE_LI_BIAS_RATE = _slotine_li.SLOTINE_LI_BIAS_RATE.name
TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

ABLATIONS = (SLOTINE_LI_BIAS, SLOTINE_LI_BIAS_RATE)


@dataclass(frozen=True)
class Case:
    scenario: str  # a built-in sep-* scenario, tuned from its hand-made file (scenarios/builtin/hand-made/)
    objective: str = "peak_error_settled[0]"
    default: bool = True  # in the default set (False: too slow for a routine run; --only NAME runs it)
    what: str = ""


CASES = (
    Case("sep-single-link-fast", what="I(t), d(t) twice as fast as the paper's single link"),
    Case("sep-single-link-payload", what="a payload grabbed (+2 kg m^2 in 0.1 s) and dropped (in 0.05 s)"),
    Case("sep-two-link-fast", what="two-link, link 2 driven harder (24 rad/s): a faster, larger disturbance"),
    Case("sep-two-link-delay", what="two-link with one sample of computation delay"),
    Case("sep-filling-fast", default=False,
         what="filling arm, 3 kg filled in 0.3 s and poured in 0.2 s (runs take seconds each: --only sep-filling-fast)"),
)


def controllers() -> list[str]:
    from ..controllers._registry import CONTROLLER_NAMES
    return [TAYLOR] + [c for c in ABLATIONS if c in CONTROLLER_NAMES]


def cases_of(only) -> list[Case]:
    if not only:
        return [c for c in CASES if c.default]
    names = [n.strip() for item in ([only] if isinstance(only, str) else only) for n in item.split(",") if n.strip()]
    by = {c.scenario: c for c in CASES}
    for n in names:
        if n not in by:
            raise ScenarioError(f"--only: unknown separation case {n!r}; allowed: {', '.join(by)}")
    return [by[n] for n in names]


def ratio(ablation, taylor) -> float | None:
    """ablation / Taylor of two best feasible errors (None when either has no feasible trial)."""
    if ablation is None or taylor is None or not (taylor > 0) or not math.isfinite(ablation):
        return None
    return ablation / taylor


def separation(out="out/separation", budget: int = 200, workers: int = 1, scheduler: str | None = None, only=None,
               seed: int = 0, population: int | None = None, settings=(), figures: bool = True, log=None) -> dict:
    """Tune every case's controllers with the same budget; write the ratios; return the manifest.

    ``settings`` (``KEY=VALUE`` strings) change every case's scenario first (e.g. a shorter run).
    """
    from .study import hand_made
    from .tuning import tune

    log = log or sys.stderr
    out = Path(out)
    names = controllers()
    rows = []
    for case in cases_of(only):
        log.write(f"tvadapt separation: {case.scenario} ({case.what}), {', '.join(names)}, budget {budget} each\n")
        m = tune(hand_made(case.scenario), names, objective=case.objective, budget=budget, workers=workers, scheduler=scheduler,
                 seed=seed, population=population, settings=settings, out=inside(out, case.scenario, field="--only"), figures=figures, log=log)
        best = {c: (r["best"]["energy"] if r["feasible"] else None) for c, r in m["results"].items()}
        cmd = {c: r["best"]["metrics"].get(f"peak_torque_command_joint{_joint(r)}") for c, r in m["results"].items()}
        rows.append({"case": case.scenario, "what": case.what, "objective": m["objective_column"], "best": best,
                     "trials": {c: r["trials"] for c, r in m["results"].items()},
                     "peak_torque_command": cmd, "ratio": {a: ratio(best.get(a), best[TAYLOR]) for a in names[1:]}})
    bar = 2.0
    wins = [r["case"] for r in rows if (r["ratio"].get(SLOTINE_LI_BIAS) or 0) >= bar]
    manifest = {"tvadapt_separation": 1, "budget": budget, "seed": seed, "settings": list(settings), "controllers": names, "cases": rows,
                "taylor_wins_2x_over_bias": wins}
    write_text_atomic(inside(out, "separation.json"), json.dumps(manifest, indent=2, allow_nan=False) + "\n")
    made = _figure(rows, names, inside(out, "figures"), log) if figures else []
    write_text_atomic(inside(out, "summary.md"), _summary(rows, names, budget, wins, made))
    return manifest


def _joint(result: dict) -> int:
    col = result["best"]["metrics"]
    keys = sorted(k for k in col if k.startswith("peak_error_settled_joint"))
    return int(keys[0].rsplit("joint", 1)[1]) if keys else 1


def _f(x, fmt="{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def _summary(rows, names, budget, wins, figures) -> str:
    abl = names[1:]
    trials = sorted({n for r in rows for n in r["trials"].values()})
    lines = ["# Where the polynomial terms pay: the Taylor law against equally tuned ablations", "",
             f"Each case: {', '.join(names)} tuned by `tvadapt tune` with the same budget (--budget {budget}: "
             f"{', '.join(map(str, trials))} trials per controller, whole generations), "
             "objective, constraints (the command within the torque limit before saturation, the estimates in their "
             "sets, a finished run) and seed. Figures: the best feasible peak error after settling (rad); ratio = "
             "ablation / Taylor (above 1 the Taylor law wins; '-' where a controller had no feasible trial).", "",
             "| case | what it tests | " + " | ".join(names) + " | " + " | ".join(f"{a} / taylor" for a in abl) + " |",
             "|---" * (2 + len(names) + len(abl)) + "|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['what']} | " + " | ".join(_f(r["best"].get(c)) for c in names) + " | "
                     + " | ".join(_f(r["ratio"].get(a), "{:.2f}") for a in abl) + " |")
    lines.append("")
    if wins:
        lines.append(f"The Taylor law beats the equally tuned constant-bias ablation by 2x or more in: {', '.join(wins)}.")
    else:
        lines.append("In no case did the Taylor law beat the equally tuned constant-bias ablation by 2x or more, within "
                     f"these cases, this budget ({', '.join(map(str, trials))} trials per controller) and the search ranges of "
                     "docs/tuning.md.")
    lines += ["", "Each case's folder holds the comparison (`<case>/summary.md`), every trial and each controller's "
              "`best.toml`.", ""]
    for f in figures:
        lines += [f"![{Path(f).stem}](figures/{Path(f).name})", ""]
    return "\n".join(lines)


def _figure(rows, names, folder: Path, log) -> list[str]:
    if missing(log, "separation", "figures not drawn"):
        return []
    plt = pyplot()
    import numpy as np

    from .._files import write_atomic
    folder.mkdir(parents=True, exist_ok=True)
    abl = names[1:]
    fig, ax = plt.subplots(figsize=(max(6, 1.8 * len(rows) + 2), 4))
    w = 0.8 / max(len(abl), 1)
    x = np.arange(len(rows))
    for k, a in enumerate(abl):
        vals = [r["ratio"].get(a) for r in rows]
        ys = [v if v is not None else np.nan for v in vals]
        ax.bar(x + (k - (len(abl) - 1) / 2) * w, ys, w, label=f"{a} / taylor-adaptive")
        for xi, v in zip(x + (k - (len(abl) - 1) / 2) * w, vals, strict=True):
            ax.text(xi, v if v is not None else 1.0, f"{v:.2f}" if v is not None else "n/a", ha="center", va="bottom", fontsize=8)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(2.0, color="tab:red", lw=0.8, ls="--", label="2x")
    ax.set_xticks(x, [r["case"] for r in rows], rotation=15, ha="right", fontsize=8)
    ax.set_ylabel("peak error ratio, ablation / Taylor")
    got = [v for r in rows for v in r["ratio"].values() if v is not None]
    if got:
        ax.set_yscale("log")
        ax.set_ylim(min(min(got), 0.5) / 1.5, max(max(got), 2.0) * 1.5)  # 1x and 2x always in view
    ax.set_title("equally tuned: above 1 the Taylor law wins")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = inside(folder, "ratios.png")
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)
    return [str(path)]
