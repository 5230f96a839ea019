"""A finished sweep's summary (best runs per metric) and figures (a metric against one key, a heat map against two)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._files import write_atomic
from .._paths import inside
from ._mpl import missing

# the figures of merit a sweep is usually chosen on (per controlled joint), smaller is better
BEST = ("peak_error_settled", "rms_error_settled", "torque_variation_per_s", "peak_torque")
FIGURE_METRICS = ("peak_error_settled", "torque_variation_per_s")
LABELS = {"peak_error": "peak |e| over the whole run (rad)",
          "peak_error_settled": "peak |e| after settling (rad)", "rms_error_settled": "RMS e after settling (rad)",
          "torque_variation_per_s": "torque variation (N m/s)", "peak_torque": "peak |tau| (N m)"}


def controlled_joints(frame) -> list[str]:
    """The joint labels of the controlled joints, from the table's columns (``joint1`` ...)."""
    return [c.removeprefix("peak_error_settled_") for c in frame.columns if c.startswith("peak_error_settled_joint")]


def _py(v):
    """A pandas cell as a plain Python value (numpy scalars become int/float/bool)."""
    return v.item() if isinstance(v, np.generic) else v


def _fmt(v) -> str:
    v = _py(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return json.dumps(v)


def summary(frame, spec) -> str:
    ok = frame[frame["status"] == "ok"]
    counts = ", ".join(f"{k}: {v}" for k, v in frame["status"].value_counts().items())
    lines = ["# tvadapt sweep", "", f"{len(frame)} runs ({counts}); swept: "
             + (", ".join(spec.keys) or "nothing") + f"; controllers: {', '.join(sorted(set(frame['controller'])))}.", "",
             "## Best runs per metric (status ok)", "",
             "| metric | best | run | controller | " + " | ".join(spec.keys) + " |",
             "|---|---|---|---|" + "---|" * len(spec.keys)]
    for j in controlled_joints(frame):
        for m in BEST:
            col = f"{m}_{j}"
            vals = ok[col].astype(float) if col in ok else None
            if vals is None or vals.notna().sum() == 0:
                continue
            i = vals.idxmin()
            row = ok.loc[i]
            lines.append(f"| {col} | {row[col]:.4g} | {row['run_id']} | {row['controller']} | "
                         + " | ".join(_fmt(row[k]) for k in spec.keys) + " |")
    bad = frame[frame["status"] != "ok"]
    if len(bad):
        lines += ["", "## Runs that did not finish ok", "", "| run | controller | status | " + " | ".join(spec.keys) + " | message |",
                  "|---|---|---|" + "---|" * len(spec.keys) + "---|"]
        for _, row in bad.head(50).iterrows():
            lines.append(f"| {row['run_id']} | {row['controller']} | {row['status']} | "
                         + " | ".join(_fmt(row[k]) for k in spec.keys) + f" | {str(row['message'])[:160]} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------

def axis_value(v):
    """A swept value as a number for an axis (a one-entry list is its entry), or None if categorical."""
    v = _py(v)
    if isinstance(v, list) and len(v) == 1:
        v = v[0]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    return None


def _axis(frame, key, spec=None):
    """(positions, tick labels or None, log scale?) of a swept key's values (log if sampled in log or spanning > 50x)."""
    nums = [axis_value(v) for v in frame[key]]
    if all(x is not None for x in nums):
        arr = np.array(nums)
        log = bool(arr.min() > 0 and (arr.max() / arr.min() > 50 or (spec is not None and key in spec.random and spec.random[key].log)))
        return arr, None, log
    text = [json.dumps(_py(v)) for v in frame[key]]
    labels = list(dict.fromkeys(text))
    pos = np.array([labels.index(t) for t in text], float)
    return pos, labels, False


def _log_y(vals) -> bool:
    v = vals[np.isfinite(vals)]
    return bool(v.size and v.min() > 0 and v.max() / v.min() > 20)


def _save(fig, path: Path) -> None:
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=130, format="png"))


def figures(frame, spec, fig_dir: Path, log) -> list[str]:
    if missing(log, "sweep"):
        return []
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    from ._figures import controller_colour
    if not spec.keys or not len(frame):
        return []
    fig_dir.mkdir(parents=True, exist_ok=True)
    joints = controlled_joints(frame)
    j = joints[0] if joints else None
    if j is None:
        return []
    made = []
    # runs shorter than loop.settle_time have no settled metrics: then the whole run's
    metrics = [m if frame[f"{m}_{j}"].astype(float).notna().any() or m != "peak_error_settled" else "peak_error"
               for m in FIGURE_METRICS]
    controllers = list(dict.fromkeys(frame["controller"]))
    ok = frame["status"] == "ok"

    def new(w, h):
        fig = Figure(figsize=(w, h), layout="constrained")
        FigureCanvasAgg(fig)
        return fig

    # --- one key: each figure metric against it -----------------------------------------
    for key in spec.keys:
        x, labels, logx = _axis(frame, key, spec)
        fig = new(7.0, 2.6 * len(metrics))
        axes = fig.subplots(len(metrics), 1, sharex=True, squeeze=False)[:, 0]
        others = len(spec.keys) > 1
        for ax, m in zip(axes, metrics, strict=True):
            col = f"{m}_{j}"
            y = frame[col].astype(float).to_numpy()
            for c in controllers:
                sel = (frame["controller"] == c).to_numpy() & ok.to_numpy() & np.isfinite(y)
                if not sel.any():
                    continue
                colour = controller_colour(c)
                xs, ys = x[sel], y[sel]
                ux = np.unique(xs)
                if ux.size == xs.size and others:  # a random key: every run its own x, no line to draw
                    ax.scatter(xs, ys, s=14, color=colour, linewidths=0, label=f"{c} (each run; the other keys vary)")
                    continue
                best = np.array([ys[xs == u].min() for u in ux])
                if others:
                    ax.scatter(xs, ys, s=9, color=colour, alpha=0.35, linewidths=0)
                ax.plot(ux, best, "o-", ms=3.5, lw=1.3, color=colour,
                        label=f"{c} (best over the other keys)" if others else c)
            failed = (~ok).to_numpy()
            if failed.any():
                ax.plot(x[failed], np.ones(failed.sum()), "x", color="crimson", ms=6, mew=1.5,
                        transform=ax.get_xaxis_transform(), clip_on=False, label="not ok (diverged, invalid)")
            if _log_y(y[ok.to_numpy()]):
                ax.set_yscale("log")
            ax.set_ylabel(LABELS[m].replace("(", f"{j}\n("))
            ax.grid(alpha=0.3, which="both")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, loc="best")
            else:
                ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center", va="center", color="0.4")
        if logx:
            from matplotlib.ticker import NullFormatter
            axes[-1].set_xscale("log")
            axes[-1].xaxis.set_minor_formatter(NullFormatter())
        if labels:
            axes[-1].set_xticks(range(len(labels)), labels, rotation=20, fontsize=8)
        axes[-1].set_xlabel(key)
        axes[0].set_title(f"{frame.attrs.get('title', 'sweep')}: {len(frame)} runs against {key}", fontsize=10)
        name = f"vs_{_slug(key)}.png"
        _save(fig, inside(fig_dir, name, field="--grid"))
        made.append(name)

    # --- two keys: a heat map of the first figure metric ----------------------------------
    if len(spec.keys) >= 2:
        k1, k2 = spec.keys[0], spec.keys[1]
        col = f"{metrics[0]}_{j}"
        x, xl, logx = _axis(frame, k1, spec)
        yv, yl, logy = _axis(frame, k2, spec)
        z = frame[col].astype(float).to_numpy()
        good = ok.to_numpy() & np.isfinite(z)
        vals = z[good]
        norm = LogNorm(vals.min(), vals.max()) if vals.size and _log_y(vals) else (
            Normalize(vals.min(), vals.max()) if vals.size else Normalize(0, 1))
        fig = new(min(4.2 * len(controllers), 13.0) + 1.0, 3.8)
        axes = fig.subplots(1, len(controllers), squeeze=False)[0]
        gridded = k1 in spec.grid and k2 in spec.grid
        mappable = None
        for ax, c in zip(axes, controllers, strict=True):
            sel = (frame["controller"] == c).to_numpy()
            if gridded:  # cells: the best (smallest) value over the other keys
                ux, uy = np.unique(x), np.unique(yv)
                Z = np.full((uy.size, ux.size), np.nan)
                fail = np.zeros_like(Z, bool)
                for a, u in enumerate(ux):
                    for b, w in enumerate(uy):
                        cell = sel & (x == u) & (yv == w)
                        if (cell & good).any():
                            Z[b, a] = z[cell & good].min()
                        elif cell.any():
                            fail[b, a] = True
                mappable = ax.imshow(np.ma.masked_invalid(Z), origin="lower", aspect="auto", norm=norm, cmap="viridis")
                for a in range(ux.size):
                    for b in range(uy.size):
                        txt = "not ok" if fail[b, a] else (f"{Z[b, a]:.2g}" if np.isfinite(Z[b, a]) else "")
                        if fail[b, a]:
                            colour = "crimson"
                        elif np.isfinite(Z[b, a]):  # dark text on light cells
                            r, g_, b_, _ = mappable.cmap(norm(Z[b, a]))
                            colour = "black" if 0.299 * r + 0.587 * g_ + 0.114 * b_ > 0.5 else "white"
                        else:
                            colour = "white"
                        ax.text(a, b, txt, ha="center", va="center", fontsize=7, color=colour)
                ax.set_xticks(range(ux.size), xl if xl else [f"{u:.6g}" for u in ux], rotation=20, fontsize=8)
                ax.set_yticks(range(uy.size), yl if yl else [f"{w:.6g}" for w in uy], fontsize=8)
            else:  # random axes: each run a point coloured by the metric
                s = sel & good
                mappable = ax.scatter(x[s], yv[s], c=z[s], norm=norm, cmap="viridis", s=28, edgecolors="none")
                f = sel & ~good
                if f.any():
                    ax.plot(x[f], yv[f], "x", color="crimson", ms=6, label="not ok")
                    ax.legend(fontsize=7)
                if logx:
                    ax.set_xscale("log")
                if logy:
                    ax.set_yscale("log")
            ax.set_xlabel(k1)
            ax.set_ylabel(k2)
            ax.set_title(c, fontsize=9)
        fig.suptitle(f"{frame.attrs.get('title', 'sweep')}: {LABELS[metrics[0]].split(' (')[0]}, {j}"
                     + (" (best over the other keys)" if len(spec.keys) > 2 and gridded else ""), fontsize=10)
        if mappable is not None:
            fig.colorbar(mappable, ax=list(axes), label=f"{LABELS[metrics[0]]}, {j}")
        name = f"heatmap_{_slug(k1)}__{_slug(k2)}.png"
        _save(fig, inside(fig_dir, name, field="--grid"))
        made.append(name)
    return made


def _slug(key: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in key)

