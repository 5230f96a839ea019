"""``tvadapt study``: run (or resume) every sub-study as a sweep, then draw the maps and the summary.

Folder layout (``DIR``, default ``out/study``): ``study.json`` (the manifest: the variants, the
axes, each sub-study's sweep folder and status, the maps), one sweep folder per sub-study
(``DIR/<variant>__<rule>/``, the layout of ``tvadapt sweep``: ``sweep.json``, ``runs.csv``,
``summary.md``), ``summary.md`` and ``figures/*.png`` (the maps). Each sweep resumes on its own:
running the study again skips every finished run, and a boundary rule the controller does not
know yet (``smooth`` until it lands) is skipped with a note and run by a later call.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from ..._errors import ScenarioError
from ..._files import write_text_atomic
from ..._paths import check_out, inside
from ..._version import __version__
from ...controllers import _taylor_adaptive
from ._design import VARIANTS, Axes, base_scenario, points, sub_studies, variant_axes

TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

MANIFEST = "study.json"


def available_rules() -> tuple[str, ...]:
    from ...engine._pack import Reset
    return tuple(r.value for r in Reset)


def study(out="out/study", only=None, workers: int | None = None, settings=(), axes: Axes | None = None,
          figures: bool = True, log=None) -> dict:
    """Run (or resume) the study into ``out``; return its manifest (also written to ``out/study.json``).

    ``only``: variant names (``single-link``, ``two-link``, ``two-link-delay``, ``filling-arm``) or
    sub-study names (``two-link__hold``), a list or a comma-separated string; ``settings``
    (``KEY=VALUE`` strings or a dict) change every variant's scenario after its own settings
    (e.g. a shorter ``loop.duration`` for a quick look); ``axes`` replaces the default axes.
    """
    from ..sweep import sweep

    log = log or sys.stderr
    axes = axes or Axes()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError(f"--workers: must be an integer >= 1, got {workers!r}")
    subs = sub_studies(only, axes)
    out = Path(out)
    known = available_rules()
    # build every base scenario and design first: a bad setting fails before anything runs
    prepared = {}
    for vname in dict.fromkeys(v for _, v, _ in subs):
        v = VARIANTS[vname]
        sc = base_scenario(v, settings)
        designs, none = points(v, sc, axes)
        prepared[vname] = (sc, designs, none)
    check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    t_all = time.monotonic()
    for name, vname, rule in subs:
        sc, designs, none = prepared[vname]
        entry: dict[str, Any] = {"name": name, "variant": vname, "rule": rule, "folder": name, "no_design": none}
        if rule not in known:
            entry.update(status="skipped", note=f"boundary rule {rule!r} is not in this tvadapt (allowed: {', '.join(known)}); "
                                                f"run the study again once it is, the other sweeps resume")
            log.write(f"tvadapt study: {name}: skipped: {entry['note']}\n")
            entries.append(entry)
            continue
        if not designs:
            entry.update(status="skipped", note="the gains rule designs none of this variant's (T, p, r) points")
            entries.append(entry)
            continue
        log.write(f"tvadapt study: {name}: {len(designs)} designs ({len(none)} (T, p, r) without a design)\n")
        t0 = time.monotonic()
        frame = sweep(sc, grid={"control.gains.reset": [rule]}, points=designs, controllers=[TAYLOR],
                      workers=workers, out=inside(out, name, field="--only"), figures=False, log=log)
        counts = {str(k): int(c) for k, c in frame["status"].value_counts().items()}
        entry.update(status="done", runs=len(frame), statuses=counts, seconds=round(time.monotonic() - t0, 2))
        entries.append(entry)
    seconds = round(time.monotonic() - t_all, 2)
    # the maps and the summary cover every sub-study in the folder, not only those this call ran (--only)
    ran = {e["name"] for e in entries}
    for name, vname, rule in sub_studies(None, axes):
        if name in ran:
            continue
        if not (inside(out, name, new=False) / "sweep.json").is_file():
            entries.append({"name": name, "variant": vname, "rule": rule, "folder": name, "status": "not run",
                            "note": "not selected (--only) in any call so far", "no_design": []})
            continue
        if vname not in prepared:
            v = VARIANTS[vname]
            sc = base_scenario(v, settings)
            prepared[vname] = (sc, *points(v, sc, axes))
        frame = _tables(out, [{"name": name, "folder": name, "status": "done"}])[name]
        entries.append({"name": name, "variant": vname, "rule": rule, "folder": name, "status": "done", "runs": len(frame),
                        "statuses": {str(k): int(c) for k, c in frame["status"].value_counts().items()},
                        "no_design": prepared[vname][2], "note": "from an earlier call"})
    order = {n: i for i, (n, _, _) in enumerate(sub_studies(None, axes))}
    entries.sort(key=lambda e: order[e["name"]])
    from ._maps import draw_maps, write_summary
    tables = _tables(out, entries)
    variants = {v: _variant_json(VARIANTS[v], prepared[v][0], axes) for v in prepared
                if any(e["variant"] == v and e["status"] == "done" for e in entries)}
    maps = draw_maps(tables, entries, variants, inside(out, "figures"), log) if figures else []
    manifest = {"tvadapt_study": 1, "tvadapt_version": __version__,
                "variants": variants,
                "axes": {"rules": list(axes.rules), "T_samples": axes.T_samples, "orders": axes.orders,
                         "dist_orders": axes.dist_orders},
                "settings": settings if isinstance(settings, dict) else list(settings),
                "sweeps": entries, "maps": maps, "seconds_this_call": seconds}
    write_summary(inside(out, "summary.md"), tables, entries, manifest)
    write_text_atomic(inside(out, MANIFEST), json.dumps(manifest, indent=2, allow_nan=False, default=_plain) + "\n")
    log.write(f"tvadapt study: {len(entries)} sub-studies in {out} ({seconds:.1f} s this call); "
              f"{out / 'summary.md'}, {len(maps)} map(s) in {out / 'figures'}\n")
    return manifest


def _plain(v):
    import numpy as np
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(type(v).__name__)


def _variant_json(v, sc, axes) -> dict:
    from ...controllers._build import control_period
    T, p, r = variant_axes(v, axes)
    return {"scenario": v.scenario, "settings": v.settings, "parameter": v.param, "w0": v.w0, "inertia": v.inertia,
            "Ts": control_period(sc), "duration": sc.loop.duration, "settle_time": sc.loop.settle_time,
            "torque_limit": list(sc.loop.torque_limit or []), "T_samples": list(T), "p": list(p), "r": list(r), "note": v.note}


def _tables(out: Path, entries) -> dict:
    """{sub-study name: its sweep table (DataFrame)} for the sub-studies that ran."""
    from ..sweep._driver import read_table
    return {e["name"]: read_table(inside(out, e["folder"], field="folder", new=False)) for e in entries if e["status"] == "done"}
