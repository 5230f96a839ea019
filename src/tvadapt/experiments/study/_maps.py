"""The study's maps (heat maps of each metric over T x rule for every (p, r), and p x r at the best T) and its summary.

Every cell is one run (one designed controller). Cells that are not a finished run are shown,
never left blank: a run that diverged (or was rejected) is black with "div", a (T, p, r) the gains
rule cannot design is grey with "n/d", a run that saturated its torque limit carries a "*".
Errors and torque variation span decades, so their colour scale is logarithmic.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..._files import write_atomic, write_text_atomic
from ..._paths import inside
from ...output._mpl import missing
from ._design import RULES, VARIANTS, label

# (metric key, colour-bar label, log scale); the value of a row is the max over the controlled joints
METRICS = (
    ("peak_error_settled", "peak |e| after settling (rad)", True),
    ("rms_error_settled", "RMS e after settling (rad)", True),
    ("torque_variation_per_s", "torque variation Σ|Δτ|/duration (N m/s)", True),
    ("peak_torque", "peak |τ| (N m); * = at the torque limit", False),
    ("lyapunov_largest_jump", "largest jump of V at a boundary (J)", True),
    ("estimate_excursion", "estimate excursion max|θ̂−centre|/half-width", False),
)


def metric(row, key: str, joints) -> float:
    """The row's value of a map metric (max over the controlled joints); NaN when missing."""
    if key == "lyapunov_largest_jump":
        v = row.get(key)
        return float(v) if v is not None and v == v else math.nan
    if key == "estimate_excursion":
        cols = [c for c in row.index if c.startswith("estimate_excursion")]
        if cols:
            vals = [float(row[c]) for c in cols if row[c] is not None and row[c] == row[c]]
            return max(vals) if vals else math.nan
        w = row.get("estimates_within_sets")
        return math.nan if w is None else (0.0 if bool(w) else 1.0)  # fallback: 1 = left P <= 1
    vals = [row.get(f"{key}_joint{j}") for j in joints]
    vals = [float(v) for v in vals if v is not None and v == v]
    return max(vals) if vals else math.nan


def saturated(row, limits, joints) -> bool:
    """Did a controlled joint's peak torque reach its limit (to 1e-9 relative: saturation clips exactly)?"""
    if not limits:
        return False
    for j in joints:
        v = row.get(f"peak_torque_joint{j}")
        if v is not None and v == v and float(v) >= limits[j - 1] * (1 - 1e-9):
            return True
    return False


def cells(tables, entries, variants) -> dict:
    """{variant: {(rule, N, p, r): cell}}, a cell = {"status", metric values..., "saturated"}; no-design cells too."""
    out: dict = {}
    for e in entries:
        if e["status"] != "done":
            continue
        v = VARIANTS[e["variant"]]
        cv = out.setdefault(e["variant"], {})
        for nd in e.get("no_design", []):
            cv[(e["rule"], nd["T_samples"], nd["p"], nd["r"])] = {"status": "no design"}
        frame = tables[e["name"]]
        joints = sorted({int(c.removeprefix("peak_error_settled_joint")) for c in frame.columns if c.startswith("peak_error_settled_joint")})
        info = variants[e["variant"]]
        for _, row in frame.iterrows():
            N, p, r = label(row, v, info["Ts"])
            cell = {"status": row["status"], "saturated": saturated(row, info["torque_limit"], joints),
                    "within_sets": bool(row["estimates_within_sets"]),
                    "has_excursion": any(c.startswith("estimate_excursion") for c in frame.columns)}
            for key, _, _ in METRICS:
                cell[key] = metric(row, key, joints)
            cv[(e["rule"], N, p, r)] = cell
    return out


def _norm(vals, log):
    from matplotlib.colors import LogNorm, Normalize
    vals = np.asarray([x for x in vals if np.isfinite(x) and (x > 0 or not log)], float)
    if vals.size == 0:
        return Normalize(0, 1)
    lo, hi = float(vals.min()), float(vals.max())
    if log and hi / lo > 1.0001:
        return LogNorm(lo, hi)
    if hi <= lo:
        hi = lo + (abs(lo) or 1.0)
    return Normalize(lo, hi)


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return ""
    if 100 <= abs(x) < 1e5:
        return f"{x:.0f}"  # torques and torque variations: whole N m, N m/s
    return f"{x:.2g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.1e}".replace("e-0", "e-")


def _new(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> None:
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def _paint(ax, grid_vals, states, sat, norm, cmap, xlabels, ylabels):
    """One heat map: values where ok, black 'div' where not ok, grey 'n/d' where no design, '—' where not run."""
    ny, nx = grid_vals.shape
    show = np.where(states == "ok", grid_vals, np.nan)
    cm = cmap.with_extremes(bad="white")
    im = ax.imshow(np.ma.masked_invalid(show), cmap=cm, norm=norm, aspect="auto", origin="upper")
    for i in range(ny):
        for j in range(nx):
            st = states[i, j]
            if st == "ok":
                val = grid_vals[i, j]
                if not np.isfinite(val):
                    ax.text(j, i, "—", ha="center", va="center", fontsize=6, color="0.4")
                    continue
                rgba = cm(norm(val))
                dark = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2] < 0.5
                ax.text(j, i, _fmt(val) + ("*" if sat[i, j] else ""), ha="center", va="center", fontsize=6,
                        color="white" if dark else "black")
            elif st == "no design":
                ax.add_patch(_rect(j, i, "0.82", hatch="///"))
                ax.text(j, i, "n/d", ha="center", va="center", fontsize=6, color="0.25")
            elif st == "":
                ax.text(j, i, "not run", ha="center", va="center", fontsize=5, color="0.5")
            else:
                ax.add_patch(_rect(j, i, "black"))
                ax.text(j, i, "div" if st == "diverged" else st[:4], ha="center", va="center", fontsize=6, color="white")
    ax.set_xticks(range(nx), xlabels, fontsize=7)
    ax.set_yticks(range(ny), ylabels, fontsize=7)
    return im


def _rect(j, i, colour, hatch=None):
    from matplotlib.patches import Rectangle
    return Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor=colour, edgecolor="0.5", hatch=hatch, lw=0.3)


def draw_maps(tables, entries, variants, fig_dir: Path, log) -> list[str]:
    """Draw every map into ``fig_dir``; return the file names."""
    if missing(log, "study", "maps skipped"):
        return []
    from matplotlib import colormaps
    made = []
    allc = cells(tables, entries, variants)
    for vname, cv in allc.items():
        info = variants[vname]
        rules = [r for r in RULES if any(k[0] == r for k in cv)]
        if not rules:
            continue
        Ns, ps, rs = info["T_samples"], info["p"], info["r"]
        ms = info["Ts"] * 1000
        xlabels = [f"{n}\n{n * ms:g}" for n in Ns]
        for key, clabel, log_scale in METRICS:
            if key == "estimate_excursion" and not any(np.isfinite(c.get(key, math.nan)) for c in cv.values()):
                continue
            fallback = key == "estimate_excursion" and not any(c.get("has_excursion") for c in cv.values())
            vals = [c.get(key, math.nan) for c in cv.values() if c["status"] == "ok"]
            norm = _norm(vals, log_scale)
            cmap = colormaps["viridis"]
            fig = _new(max(6.4, 1.2 + 3.1 * len(rs)), 0.6 + (0.35 * len(rules) + 0.75) * len(ps))
            axes = fig.subplots(len(ps), len(rs), squeeze=False)
            im = None
            for a, p in enumerate(ps):
                for b, r in enumerate(rs):
                    g = np.full((len(rules), len(Ns)), np.nan)
                    st = np.full((len(rules), len(Ns)), "", dtype=object)
                    sat = np.zeros((len(rules), len(Ns)), bool)
                    for i, rule in enumerate(rules):
                        for j, n in enumerate(Ns):
                            c = cv.get((rule, n, p, r))
                            if c is None:
                                continue
                            st[i, j] = c["status"]
                            g[i, j] = c.get(key, math.nan)
                            sat[i, j] = c.get("saturated", False)
                    ax = axes[a, b]
                    im = _paint(ax, g, st, sat, norm, cmap, xlabels if a == len(ps) - 1 else [""] * len(Ns), rules)
                    ax.set_title(f"p = {p}, r = {r}", fontsize=8)
                    if a == len(ps) - 1:
                        ax.set_xlabel("interval T (samples; ms below)", fontsize=7)
            if im is not None:
                cb = fig.colorbar(im, ax=axes, shrink=0.9)
                cb.set_label(("estimates left P <= 1 (1) or not (0)" if fallback else clabel), fontsize=8)
            fig.suptitle(f"{vname}: {clabel.split(';')[0]}\nover T x boundary rule, per (p, r); "
                         + f"w0 = {info['w0']:g} rad/s", fontsize=9)
            name = f"{vname}__{key}.png"
            _save(fig, inside(fig_dir, name, field="variant"))
            made.append(name)
        # p x r at the best T (smallest peak settled error among the ok runs), per rule
        fig = _new(0.8 + 2.6 * len(rules), 0.9 + 0.55 * len(ps))
        axes = fig.subplots(1, len(rules), squeeze=False)[0]
        vals = [c["peak_error_settled"] for c in cv.values() if c["status"] == "ok"]
        norm = _norm(vals, True)
        im = None
        for ax, rule in zip(axes, rules, strict=True):
            g = np.full((len(ps), len(rs)), np.nan)
            st = np.full((len(ps), len(rs)), "", dtype=object)
            sat = np.zeros((len(ps), len(rs)), bool)
            best_n = np.zeros((len(ps), len(rs)), int)
            for a, p in enumerate(ps):
                for b, r in enumerate(rs):
                    cs = [(n, cv[(rule, n, p, r)]) for n in Ns if (rule, n, p, r) in cv]
                    oks = [(n, c) for n, c in cs if c["status"] == "ok" and np.isfinite(c["peak_error_settled"])]
                    if oks:
                        n, c = min(oks, key=lambda nc: nc[1]["peak_error_settled"])
                        g[a, b], st[a, b], sat[a, b], best_n[a, b] = c["peak_error_settled"], "ok", c["saturated"], n
                    elif cs:
                        st[a, b] = "no design" if all(c["status"] == "no design" for _, c in cs) else "diverged"
            im = _paint(ax, g, st, sat, norm, colormaps["viridis"], [f"r = {r}" for r in rs], [f"p = {p}" for p in ps])
            for a in range(len(ps)):
                for b in range(len(rs)):
                    if st[a, b] == "ok":
                        ax.text(b, a + 0.3, f"T = {best_n[a, b]}", ha="center", va="center", fontsize=5.5,
                                color="0.9" if norm(g[a, b]) < 0.5 else "0.1")
            ax.set_title(rule, fontsize=8)
        if im is not None:
            cb = fig.colorbar(im, ax=axes, shrink=0.9)
            cb.set_label("peak |e| after settling (rad)\nat the best T (samples)", fontsize=7)
        fig.suptitle(f"{vname}: p x r at the best interval T, per boundary rule", fontsize=9)
        name = f"{vname}__p_r_best_T.png"
        _save(fig, inside(fig_dir, name, field="variant"))
        made.append(name)
    return made


def best_rows(cv, n=5, unsaturated=True):
    """The n best cells by peak settled error (ok, and not at the torque limit when ``unsaturated``)."""
    ok = [(k, c) for k, c in cv.items() if c["status"] == "ok" and np.isfinite(c["peak_error_settled"])
          and not (unsaturated and c["saturated"])]
    return sorted(ok, key=lambda kc: kc[1]["peak_error_settled"])[:n]


def write_summary(path: Path, tables, entries, manifest) -> None:
    allc = cells(tables, entries, manifest["variants"])
    lines = ["# tvadapt study: the interval T, the orders p and r, and the boundary rule", "",
             "Every cell of every map is one run of `taylor-adaptive` whose gains were designed for its own (T, p, r) "
             "by one rule (`tvadapt.experiments.study._gains`): the averaged linearised s-loop's poles all at -w0 "
             "(Kv = (r+1) I w0 and the disturbance gains from the binomial coefficients of (s + w0)^(r+1), with the "
             "interval's moments), and each higher parameter coefficient adapting at the rate of k0. w0 is fixed per "
             "variant. Metrics are the maximum over the controlled joints. `n/d`: the rule has no positive gains for "
             "that (T, r) (w0 T too large); `div`: the run diverged; `*`: the torque reached its limit.", "",
             "## Sub-studies", "", "| sub-study | variant | rule | status | runs | statuses | no design | seconds |",
             "|---|---|---|---|---|---|---|---|"]
    for e in entries:
        st = ", ".join(f"{k} {v}" for k, v in e.get("statuses", {}).items())
        lines.append(f"| {e['name']} | {e['variant']} | {e['rule']} | {e['status']}"
                     + (f" ({e['note']})" if e.get("note") else "")
                     + f" | {e.get('runs', 0)} | {st} | {len(e.get('no_design', []))} | {e.get('seconds', '')} |")
    for vname, cv in allc.items():
        info = v = manifest["variants"][vname]
        lines += ["", f"## {vname}", "",
                  f"Scenario `{v['scenario']}`" + (f" with {', '.join(f'`{k} = {x}`' for k, x in v['settings'].items())}" if v["settings"] else "")
                  + f"; Ts = {v['Ts'] * 1000:g} ms, duration {v['duration']:g} s, errors after {v['settle_time']:g} s; "
                  + f"w0 = {v['w0']:g} rad/s, design inertia {', '.join(f'{x:g}' for x in v['inertia'])} kg m^2"
                  + (f" ({v['note']}). " if v["note"] else ". ")
                  + f"Time-varying parameter `{v['parameter']}` at order p in {v['p']}, r in {v['r']}, T in {v['T_samples']} samples.", ""]
        rows = best_rows(cv)
        if rows:
            lines += ["Best settings by peak error after settling (status ok, below the torque limit):", "",
                      "| rule | T (samples) | T (ms) | p | r | peak e (rad) | RMS e (rad) | torque variation (N m/s) | peak τ (N m) "
                      "| largest V jump | estimates in P <= 1 |",
                      "|---|---|---|---|---|---|---|---|---|---|---|"]
            for (rule, n, p, r), c in rows:
                lines.append(f"| {rule} | {n} | {n * info['Ts'] * 1000:g} | {p} | {r} | {c['peak_error_settled']:.3g} | "
                             f"{c['rms_error_settled']:.3g} | {c['torque_variation_per_s']:.3g} | {c['peak_torque']:.4g} | "
                             f"{c['lyapunov_largest_jump']:.3g} | {'yes' if c['within_sets'] else 'no'} |")
        lines += ["", "What the runs say (computed from the table):", ""]
        lines += [f"- {s}" for s in _facts(cv, info)]
        lines += ["", "Maps:", ""]
        for key, clabel, log_scale in METRICS:
            fn = f"{vname}__{key}.png"
            if fn in manifest["maps"]:
                if key == "estimate_excursion" and not any(c.get("has_excursion") for c in cv.values()):
                    clabel = "whether an estimate left its projection set P <= 1 (1) or not (0); the excursion metric is not in this tvadapt"
                lines.append(f"- `{fn}`: {clabel} over T x rule, one panel per (p, r){' (log colour scale)' if log_scale else ''}.")
                lines += ["", f"![{vname} {key}](figures/{fn})", ""]
        fn = f"{vname}__p_r_best_T.png"
        if fn in manifest["maps"]:
            lines += [f"- `{fn}`: the smallest peak error over T for each (p, r) and rule, the T that gave it written in the cell.",
                      "", f"![{vname} p x r](figures/{fn})", ""]
    write_text_atomic(path, "\n".join(lines) + "\n")


def _facts(cv, info) -> list[str]:
    out = []
    rules = [r for r in RULES if any(k[0] == r for k in cv)]
    ok = {k: c for k, c in cv.items() if c["status"] == "ok" and np.isfinite(c["peak_error_settled"])}
    for rule in rules:
        mine = {k: c for k, c in cv.items() if k[0] == rule}
        good = {k: c for k, c in mine.items() if k in ok}
        bad = [k for k, c in mine.items() if c["status"] not in ("ok", "no design")]
        sat = [k for k, c in good.items() if c["saturated"]]
        if good:
            k, c = min(good.items(), key=lambda kc: kc[1]["peak_error_settled"])
            out.append(f"`{rule}`: best peak error {c['peak_error_settled']:.3g} rad at T = {k[1]} samples, p = {k[2]}, r = {k[3]}; "
                       f"{len(bad)} of {len(mine)} runs not ok (diverged or rejected), {len(sat)} at the torque limit, "
                       f"{sum(1 for c in mine.values() if c['status'] == 'no design')} without a design.")
    for key, name in ((3, "r"), (2, "p")):
        vals = sorted({k[key] for k in ok})
        if len(vals) > 1:
            best = {x: min(c["peak_error_settled"] for k, c in ok.items() if k[key] == x) for x in vals}
            out.append(f"best peak error by {name} (over T and rules): " + ", ".join(f"{name} = {x}: {b:.3g}" for x, b in best.items()))
    Ns = sorted({k[1] for k in ok})
    if len(Ns) > 1:
        best = {n: min(c["peak_error_settled"] for k, c in ok.items() if k[1] == n) for n in Ns}
        out.append("best peak error by T (samples; over p, r and rules): " + ", ".join(f"{n}: {b:.3g}" for n, b in best.items()))
    jumps = [c["lyapunov_largest_jump"] for c in ok.values() if np.isfinite(c["lyapunov_largest_jump"])]
    if jumps:
        by_rule = {r: np.nanmedian([c["lyapunov_largest_jump"] for k, c in ok.items() if k[0] == r]) for r in rules
                   if any(k[0] == r for k in ok)}
        out.append("median largest V jump at a boundary by rule: " + ", ".join(f"{r}: {v:.3g}" for r, v in by_rule.items()))
    left = [k for k, c in ok.items() if not c["within_sets"]]
    out.append(f"{len(left)} of {len(ok)} finished runs had an estimate leave P <= 1" if left else
               f"every one of the {len(ok)} finished runs kept its estimates in P <= 1")
    return out
