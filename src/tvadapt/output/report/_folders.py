"""What each kind of tvadapt folder contributes to the report, recognised by its manifest.

``claims.json`` = a ``tvadapt reproduce`` folder, ``sweep.json`` = ``tvadapt sweep``,
``tune.json`` = ``tvadapt tune``, ``study.json`` = ``tvadapt study``; any other folder
contributes its ``summary.md`` and ``figures/*.png``. Every folder's sub-folders (but
``figures/`` and a reproduce folder's ``runs/``, which has its own table) are rendered as
nested sections, so a study shows each of its sweeps and a folder of sweeps shows them all.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import statistics
from pathlib import Path

from ..._errors import ScenarioError
from ._page import Page, esc, fmt

# what `tvadapt reproduce` reproduces: the report's title names it
PAPER = "On the adaptive control of mechanical systems with time-varying parameters and disturbances"
# the figure a reproduce page opens with, the first of these that the folder has: every controller's peak error and
# torque variation on the paper's two-link arm as a digital twin (the README's comparison)
LEAD_FIGURES = ("controllers_paper-two-link.png", "controllers_paper-two-link-ideal.png", "controllers_paper-single-link.png",
                "compare_robust_adaptive.png")
LEAD_SCENARIOS = ("paper-two-link", "paper-two-link-ideal", "paper-single-link")  # the runs the recommendation reads

MANIFESTS = (("study.json", "study"), ("tune.json", "tune"), ("claims.json", "reproduce"), ("sweep.json", "sweep"))
KIND_TITLES = {"study": "Study", "tune": "Tuning", "reproduce": "Reproduction of the paper", "sweep": "Sweep", None: "Folder"}
EXPECTED = ("a tvadapt folder: claims.json (reproduce), sweep.json (sweep), tune.json (tune), study.json (study), "
            "or a summary.md or figures/*.png")
TABLE_ROWS = 20  # first rows of a sweep or trials table shown; the statistics cover every row
VERDICT_CLASSES = {"holds", "does-not-hold", "not-comparable"}

# captions of the figures `tvadapt reproduce` draws (the figures carry their own titles too)
CAPTIONS = {
    "fig1_robust_states.png": "Robust control (22): position, velocity and tracking error (cf. the paper's Fig. 1)",
    "fig2_inertia_disturbance.png": "The time-varying inertia I(t) and disturbance d(t) of the single link (cf. Fig. 2)",
    "fig3_robust_torque.png": "Robust control (22): the control effort (cf. Fig. 3)",
    "fig4_adaptive_states.png": "Adaptive control (25): position, velocity and tracking error (cf. Fig. 4)",
    "fig5_adaptive_torque.png": "Adaptive control (25): the control effort (cf. Fig. 5)",
    "fig7_two_link.png": "The two-link arm under the adaptive law (cf. Fig. 7)",
    "fig8_computed_I_d.png": "The two-link arm: the inertia and disturbance link 1 sees (cf. Fig. 8)",
    "fig9_estimates.png": "The two-link arm: the estimated coefficients within their projection sets (cf. Fig. 9)",
    "compare_robust_adaptive.png": "paper-single-link: robust (22) against adaptive (25)",
    "filling_arm.png": "filling-arm: every controller on the three-link arm whose payload fills and pours",
}


def kind(folder: Path) -> str | None:
    for name, k in MANIFESTS:
        if (folder / name).is_file():
            return k
    return None


def page_title(folder: Path) -> str:
    """What the folder holds, from its manifest: the paper reproduced, the keys swept, the controllers tuned; a folder
    without one is named by its name."""
    k = kind(folder)
    try:
        manifest = read_json(folder / f"{k}.json", "manifest") if k in ("sweep", "tune", "study") else None
    except ScenarioError:
        manifest = None  # the page's own section says what is wrong with it
    m: dict = manifest if isinstance(manifest, dict) else {}
    if k == "reproduce":
        return f"Reproduction of “{PAPER}”"
    d: dict = m["definition"] if isinstance(m.get("definition"), dict) else {}
    if k == "sweep":
        keys = [*(d.get("grid") or {}), *(d.get("random") or {}), *{k for p in d.get("points") or [] for k in p}]
        return f"Sweep over {', '.join(map(str, keys))}" if keys else f"Sweep: {folder.resolve().name}"
    if k == "tune":
        names = [str(n) for n in (m.get("compare") or [d.get("controller")]) if n]
        where = m.get("scenario")
        if not names and not where:
            return f"Tuning: {folder.resolve().name}"
        return "Tuning of " + (", ".join(names) or "a controller") + (f" on {where}" if where else "")
    if k == "study":
        variants = ", ".join(map(str, m.get("variants") or {}))
        return "Study of the interval T, the orders p and r and the boundary rule" + (f" ({variants})" if variants else "")
    return f"Results in {folder.resolve().name}"


def caption(path: Path) -> str:
    name = path.name
    if name in CAPTIONS:
        return CAPTIONS[name]
    stem = path.stem
    m = re.fullmatch(r"controllers_(.+)", stem)
    if m:
        return f"{m.group(1)}: the figures of merit of every controller"
    m = re.fullmatch(r"compare_(.+)", stem)
    if m:
        return f"{m.group(1)}: every controller's tracking error and torque"
    m = re.fullmatch(r"vs_(.+)", stem)
    if m:
        return f"The figures of merit against {m.group(1)}"
    m = re.fullmatch(r"heatmap_(.+)__(.+)", stem)
    if m:
        return f"Map of the first figure of merit against {m.group(1)} and {m.group(2)}"
    return stem.replace("_", " ")


def read_json(path: Path, what: str):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError(f"{path}: cannot read the {what} ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); "
                            f"expected the JSON file tvadapt writes") from None


def figures_of(folder: Path) -> list[Path]:
    """The folder's ``figures/*.png``; a link that leads outside the folder is not followed (nor embedded)."""
    d = folder / "figures"
    if not d.is_dir():
        return []
    real = folder.resolve()
    return sorted(p for p in d.glob("*.png") if p.is_file() and p.resolve().is_relative_to(real))


def has_content(folder: Path) -> bool:
    """A folder the report can render: a manifest, a summary.md or figures, here or in a sub-folder."""
    if kind(folder) or (folder / "summary.md").is_file() or figures_of(folder):
        return True
    return any(has_content(c) for c in subfolders(folder, None))


def subfolders(folder: Path, k: str | None) -> list[Path]:
    skip = {"figures"} | ({"runs"} if k == "reproduce" else set())
    return sorted(c for c in folder.iterdir() if c.is_dir() and not c.is_symlink() and not c.name.startswith(".") and c.name not in skip)


# ---------------------------------------------------------------------------------------
# one folder
# ---------------------------------------------------------------------------------------

def section(page: Page, folder: Path, level: int, title: str | None) -> None:
    """Render ``folder`` at heading ``level`` (its title, if any, at that level and its parts one below)."""
    k = kind(folder)
    if title is not None:
        page.folder_ids[folder.resolve()] = page.heading(level, title)
        level += 1
    if k == "sweep":
        manifest = read_json(folder / "sweep.json", "sweep manifest")
        _sweep_made(page, folder, manifest, level)
    elif k == "reproduce":
        claims = read_json(folder / "claims.json", "claims table")
        _check_claims(folder / "claims.json", claims)
        if title is None:  # the page's own folder: it opens with the figure, the verdicts and the pick
            _lead(page, folder, claims)
        _claims(page, folder / "claims.json", claims, level)
    elif k in ("tune", "study"):
        manifest = read_json(folder / f"{k}.json", f"{k} manifest")
        if not isinstance(manifest, dict):
            raise ScenarioError(f"{folder / (k + '.json')}: expected a JSON object (the {k} manifest), got {type(manifest).__name__}")
        page.heading(level, "What made it")
        page.key_values(_flatten(manifest, skip=_best_keys(manifest) if k == "tune" else ()))
    if k == "reproduce":  # its summary.md is the table of every run: after the figures, with the run tables
        _figures(page, folder, k, level)
        _summary(page, folder, level)
    else:
        _summary(page, folder, level)
        _figures(page, folder, k, level)
    # the tables of every run last: reference material, after what a reader looks at first
    if k == "sweep":
        _sweep_table(page, folder, level)
    if k == "reproduce":
        _runs(page, folder / "runs", level)
    if k == "tune":
        _tune(page, folder, manifest, level)
    for child in subfolders(folder, k):
        if has_content(child):
            ck = kind(child)
            section(page, child, level, f"{KIND_TITLES[ck]}: {child.relative_to(page.root)}")


def _summary(page: Page, folder: Path, level: int) -> None:
    if (folder / "summary.md").is_file():
        text = (folder / "summary.md").read_text(encoding="utf-8", errors="replace")
        if not re.match(r"\s*# ", text):
            page.heading(level, "Summary")
            page.markdown(text, folder, level)
        else:  # its top heading becomes this level's
            page.markdown(text, folder, level - 1)


def _figures(page: Page, folder: Path, k: str | None, level: int) -> None:
    figs = [p for p in figures_of(folder) if p.resolve() not in page.embedded]
    if figs:
        page.heading(level, "Figures" if k != "study" else "Maps")
        for p in figs:
            page.figure(p, caption(p))


# ---------------------------------------------------------------------------------------
# the first screen of a reproduce page
# ---------------------------------------------------------------------------------------

def _lead(page: Page, folder: Path, claims: list) -> None:
    """The figure, the claims' verdicts in one line and which controller to pick, above the table of contents."""
    counts = {v: sum(c["verdict"] == v for c in claims) for v in ("holds", "does-not-hold", "not-comparable")}
    failed = [str(c["claim"]) for c in claims if c["verdict"] == "does-not-hold"]
    n = counts["does-not-hold"]
    verdicts = (f"<p><strong>The paper's claims:</strong> <span class=\"tally holds\">{counts['holds']} of {len(claims)} hold</span> "
                f"<span class=\"tally does-not-hold\">{n} {'does' if n == 1 else 'do'} not</span> "
                f"<span class=\"tally not-comparable\">{counts['not-comparable']} cannot be compared</span>"
                + (f" (does not hold: {'; '.join(esc(f) for f in failed)})" if failed else "")
                + ' &mdash; <a href="#the-paper-s-claims-checked">the table</a>.</p>')
    parts = [verdicts]
    pick = recommendation(folder / "runs")
    if pick:
        parts.append(f"<p><strong>Which controller to pick:</strong> {pick}</p>")
    names = {p.name: p for p in figures_of(folder)}
    lead = next((names[n] for n in LEAD_FIGURES if n in names), None) or next(iter(names.values()), None)
    if lead is not None:
        parts.append(page.figure_html(lead, caption(lead)))
    page.lead.extend(parts)


def _settled(d: Path) -> tuple[float, float] | None:
    """(peak error after settling, torque variation) of the first controlled joint of a run that finished ok."""
    try:
        m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
        e, v = _number(m["peak_error_settled"][:1]), _number(m["torque_variation_per_s"][:1])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None
    if m.get("status") != "ok" or e is None or v is None:
        return None
    return e, v


def recommendation(runs: Path) -> str:
    """Which controller to pick, read from the runs of the first of :data:`LEAD_SCENARIOS` the folder has: the smallest
    peak error after settling, the controllers within 2x of it, and of those the smoothest torque (HTML)."""
    for scenario in LEAD_SCENARIOS:
        got: dict[str, tuple[float, float]] = {}
        for d in sorted(runs.glob(f"{scenario}__*")):
            x = _settled(d) if d.is_dir() else None
            if x is not None:
                got[d.name.split("__", 1)[1]] = x
        if len(got) >= 2:
            break
    else:
        return ""
    ranked = sorted(got, key=lambda c: got[c][0])
    best = got[ranked[0]][0]
    near = [c for c in ranked if got[c][0] <= 2 * best]
    smooth = min(near, key=lambda c: got[c][1])
    far = [c for c in ranked if c not in near]
    text = (f"on <code>{esc(scenario)}</code>, the controllers within 2&times; of the smallest peak error after settling "
            "(link 1; torque variation, the chattering figure, beside it): "
            + ", ".join(f"<code>{esc(c)}</code> {got[c][0]:.2e} rad, {got[c][1]:.3g} N m/s" for c in near)
            + (f"; of these, <code>{esc(smooth)}</code> has the smoothest torque." if len(near) > 1 else "."))
    if far:
        worst = far[-1]
        text += (f" The others track {got[far[0]][0] / best:.0f}&ndash;{got[worst][0] / best:.0f}&times; worse: "
                 + ", ".join(f"<code>{esc(c)}</code>" for c in far) + ".")
    return text


# ---------------------------------------------------------------------------------------
# manifests
# ---------------------------------------------------------------------------------------

def _flatten(d: dict, prefix: str = "", skip=(), depth: int = 2) -> list[tuple[str, object]]:
    out = []
    for key, v in d.items():
        if key in skip:
            continue
        name = f"{prefix}{key}"
        if isinstance(v, dict) and depth > 1 and v and len(v) <= 16:
            out += _flatten(v, name + ".", depth=depth - 1)
        else:
            out.append((name, v))
    return out


def _sweep_made(page: Page, folder: Path, manifest, level: int) -> None:
    if not isinstance(manifest, dict) or "definition" not in manifest or "columns" not in manifest:
        raise ScenarioError(f"{folder / 'sweep.json'}: not a sweep manifest (expected 'definition' and 'columns', as tvadapt sweep writes)")
    d = manifest["definition"]
    items = [("made by", "tvadapt sweep"), ("tvadapt version", manifest.get("tvadapt_version")), ("runs", manifest.get("runs"))]
    items += [(f"grid {k}", v) for k, v in (d.get("grid") or {}).items()]
    items += [(f"random {k}", v) for k, v in (d.get("random") or {}).items()]
    if d.get("random"):
        items += [("samples", d.get("samples")), ("seed", d.get("seed"))]
    items += [("controllers", [c or "(the scenario's)" for c in d.get("controllers") or []]),
              ("base scenario sha256", d.get("base_scenario_sha256"))]
    page.heading(level, "What made it")
    page.key_values(items)


def _check_claims(path: Path, claims) -> None:
    if not isinstance(claims, list) or not all(isinstance(c, dict) and {"claim", "verdict"} <= set(c) for c in claims):
        raise ScenarioError(f"{path}: not a claims table (expected a list of objects with 'claim' and 'verdict')")


def _claims(page: Page, path: Path, claims, level: int) -> None:
    _check_claims(path, claims)
    page.add("<p>Made by <code>tvadapt reproduce</code>: every scenario of the paper with every controller, each claim "
             "checked against what the runs measured; the reproducibility record of every run is in the last table.</p>")
    page.heading(level, "The paper's claims, checked")
    counts = {v: sum(c["verdict"] == v for c in claims) for v in ("holds", "does-not-hold", "not-comparable")}
    page.add(f"<p>{counts['holds']} of {len(claims)} claims hold, {counts['does-not-hold']} do not, "
             f"{counts['not-comparable']} cannot be compared (the reason says why).</p>")
    rows = []
    for i, c in enumerate(claims, 1):
        v = str(c["verdict"])
        cls = v if v in VERDICT_CLASSES else "not-comparable"
        rows.append([str(i), esc(c["claim"]), esc(c.get("where", "")), esc(c.get("paper", "")), esc(c.get("measured", "")),
                     f'<span class="verdict {cls}">{esc(v)}</span>', esc(c.get("reason", ""))])
    page.table(["#", "claim", "where", "the paper", "measured here", "verdict", "reason"], rows,
               cls="claims", raw_columns=frozenset(range(7)))


# ---------------------------------------------------------------------------------------
# tables: a sweep's runs, a tune's trials, a reproduce folder's runs
# ---------------------------------------------------------------------------------------

def _number(v):
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, float)):
        return float(v) if math.isfinite(float(v)) else None
    if isinstance(v, list) and len(v) == 1:
        return _number(v[0])
    return None


def _stats_rows(groups: dict[str, list[dict]], columns: list[str]) -> list[list]:
    rows = []
    for g, recs in groups.items():
        for c in columns:
            vals = [x for x in (_number(r.get(c)) for r in recs) if x is not None]
            if vals:
                rows.append([g, c, len(vals), min(vals), statistics.median(vals), max(vals)])
    return rows


def _sweep_table(page: Page, folder: Path, level: int) -> None:
    from ...experiments.sweep._driver import TABLE, read_table
    from .._sweep import BEST, controlled_joints

    if not (folder / TABLE).is_file():
        raise ScenarioError(f"{folder / TABLE}: missing (a sweep folder holds sweep.json and its table {TABLE})")
    frame = read_table(folder)
    man = read_json(folder / "sweep.json", "sweep manifest")
    d = man["definition"]
    keys = list(d.get("grid") or {}) + list(d.get("random") or {})
    joints = controlled_joints(frame)
    metrics = [f"{m}_{j}" for m in BEST for j in joints if f"{m}_{j}" in frame.columns][:8]
    shown = [c for c in metrics if c.endswith(f"_{joints[0]}")][:4] if joints else []
    recs = frame.to_dict("records")
    ok = [r for r in recs if r.get("status") == "ok"]
    page.heading(level, "The sweep's table")
    counts = ", ".join(f"{k} {v}" for k, v in frame["status"].value_counts().items()) if len(frame) else "none"
    page.add(f"<p>{len(frame)} runs ({esc(counts)}) in <code>{esc(TABLE)}</code>"
             + (f"; the first {TABLE_ROWS} in definition order:" if len(frame) > TABLE_ROWS else ":") + "</p>")
    header = ["run", "controller", *keys, "status", *shown]
    page.table(header, [[r.get(h if h != "run" else "run_id") for h in header] for r in recs[:TABLE_ROWS]])
    stats = _stats_rows({c: [r for r in ok if r["controller"] == c] for c in dict.fromkeys(r["controller"] for r in ok)}, metrics)
    if stats:
        page.add("<p>Statistics over the runs that finished ok, per controller:</p>")
        page.table(["controller", "metric", "runs", "min", "median", "max"], stats)


def read_csv(path: Path) -> tuple[list[str], list[dict]]:
    """A CSV table written by tvadapt (a trailing crc32 column is dropped); cells parsed as JSON where they are."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the table ({exc})") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ScenarioError(f"{path}: empty table (expected a header line and one line per trial)")
    header = rows[0]
    keep = [i for i, h in enumerate(header) if h != "crc32"]
    out = []
    for r in rows[1:]:
        if len(r) != len(header):  # a partial last line of an interrupted run
            continue
        rec = {}
        for i in keep:
            cell = r[i]
            try:
                rec[header[i]] = json.loads(cell) if cell else None
            except ValueError:
                rec[header[i]] = cell
        out.append(rec)
    return [header[i] for i in keep], out


def _best_keys(manifest: dict) -> list[str]:
    return [k for k, v in manifest.items() if "best" in k.lower() and isinstance(v, dict)]


def _tune(page: Page, folder: Path, manifest: dict, level: int) -> None:
    """The best gains and metrics, ``best.toml`` and the trials: the best feasible ones first when the manifest names the objective."""
    for k in _best_keys(manifest):
        page.heading(level, k.replace("_", " ").capitalize())
        page.key_values(_flatten(manifest[k], depth=3))
    if (folder / "best.toml").is_file():
        text = (folder / "best.toml").read_text(encoding="utf-8", errors="replace")
        page.heading(level, "The best gains as a scenario file")
        page.add(f"<p><code>best.toml</code>, which <code>tvadapt run {esc(folder.name)}/best.toml</code> accepts "
                 f"({text.count(chr(10))} lines):</p>")
        page.add(f"<details><summary>best.toml</summary><pre><code>{esc(text)}</code></pre></details>")
    if not (folder / "trials.csv").is_file():
        return
    header, recs = read_csv(folder / "trials.csv")
    objective = manifest.get("objective_column")
    space = (manifest.get("definition") or {}).get("space") if isinstance(manifest.get("definition"), dict) else None
    names = [v["name"] for v in space or [] if isinstance(v, dict) and "name" in v]
    # the rows shown are feasible ones when the table says which: its feasibility columns would only repeat it
    shown = [c for c in ("trial", "generation", *names, objective) if c and c in header] or header[:14]
    page.heading(level, "Trials")
    feasible = [r for r in recs if r.get("feasible") is True] if "feasible" in header else recs
    if objective in header:
        best = sorted((r for r in feasible if _number(r.get(objective)) is not None), key=lambda r: _number(r[objective]))
        page.add(f"<p>{len(recs)} trials in <code>trials.csv</code>, {len(feasible)} feasible; "
                 f"the {min(TABLE_ROWS, len(best))} feasible trials with the smallest <code>{esc(objective)}</code>:</p>")
        rows = best[:TABLE_ROWS]
    else:
        page.add(f"<p>{len(recs)} trials in <code>trials.csv</code>" + (f"; the first {TABLE_ROWS}:" if len(recs) > TABLE_ROWS else ":") + "</p>")
        rows = recs[:TABLE_ROWS]
    page.table(shown, [[r.get(h) for h in shown] for r in rows])
    numeric = [h for h in (([objective] if objective in header else []) + names or header)
               if any(_number(r.get(h)) is not None for r in feasible)][:16]
    stats = _stats_rows({"feasible trials" if "feasible" in header else "all trials": feasible}, numeric)
    if stats:
        page.add("<p>Statistics over " + ("the feasible trials:" if "feasible" in header else "every trial:") + "</p>")
        page.table(["trials", "column", "values", "min", "median", "max"], stats)


def _attrs(path: Path) -> dict:
    """A result file's global attributes, read with h5py alone (fast: no variable is read; ``tvadapt verify`` checks the data)."""
    import h5py

    def plain(v):
        if isinstance(v, bytes):
            return v.decode("utf-8", "replace")
        if hasattr(v, "tolist"):
            v = v.tolist()
            return v[0] if isinstance(v, list) and len(v) == 1 else v
        return v

    try:
        with h5py.File(path, "r") as h:
            return {k: plain(v) for k, v in h.attrs.items() if k != "scenario_toml"}
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{path}: not a readable result file ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None


def _runs(page: Page, runs: Path, level: int) -> None:
    """The reproducibility record (docs/reliability.md): per run, what made it and its checksums."""
    if not runs.is_dir():
        return
    rows: list = []
    made: dict = {}
    for d in sorted(p for p in runs.iterdir() if p.is_dir()):
        status, peak, seed, sha, whole = "-", None, None, None, "-"
        if (d / "metrics.json").is_file():
            m = read_json(d / "metrics.json", "run's metrics")
            status = m.get("status", "-")
            pe = m.get("peak_error_settled") or m.get("peak_error") or []
            peak = ", ".join(f"{x:.3g}" for x in pe if isinstance(x, (int, float))) or None
        if (d / "result.nc").is_file():
            try:
                a = _attrs(d / "result.nc")
            except ScenarioError as exc:
                whole = f'<span class="warn">{esc(str(exc).split(": ", 1)[-1])}</span>'
            else:
                whole = f"<code>{esc(str(a.get('tvadapt_sha256', '-'))[:16])}</code>"
                seed, sha = a.get("seed"), str(a.get("data_sha256", ""))[:16] or None
                rec = tuple((k, str(a[k])) for k in sorted(a) if k.endswith("_version") or k == "platform")
                made[rec] = made.get(rec, 0) + 1
        rows.append([esc(d.name), esc(status), esc(peak or "-"), esc(fmt(seed)), f"<code>{esc(sha or '-')}</code>", whole])
    if not rows:
        return
    page.heading(level, "The runs and what made them")
    for rec, n in made.items():
        page.add(f"<p>{n} run file(s) made with:</p>")
        page.key_values(list(rec))
    page.add("<p>Each run's folder under <code>runs/</code>: its status, peak error after settling per controlled joint (rad), "
             "the seed, and the first 16 hex digits of the checksums stored in <code>result.nc</code>: <code>data_sha256</code> "
             "(of what the run computed and was asked: equal on every rerun of the same scenario and seed) and "
             "<code>tvadapt_sha256</code> (of the whole file; <code>tvadapt verify runs/*/result.nc</code> checks it).</p>")
    page.table(["run", "status", "peak error settled (rad)", "seed", "data_sha256", "tvadapt_sha256"], rows,
               raw_columns=frozenset(range(6)))
