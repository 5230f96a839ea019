"""``tvadapt reproduce``: the paper's results from one command, into one folder.

Layout: ``DIR/claims.json``, ``DIR/claims.md``, ``DIR/summary.md``, ``DIR/figures/*.png``,
``DIR/runs/<scenario>__<controller>/{metrics.json, result.nc}``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .._files import write_text_atomic
from .._paths import check_out, component, inside
from ..controllers import _robust, _taylor_adaptive
from ..controllers._registry import CONTROLLER_NAMES
from ..scenarios import scenario as load_scenario
from ..scenarios._io import with_settings
from ..simulation._loop import simulate
from . import _claims as claims_mod

ROBUST = _robust.ROBUST.name
TAYLOR = _taylor_adaptive.TAYLOR_ADAPTIVE.name

PAPER_SCENARIOS = ("paper-single-link", "paper-two-link", "paper-two-link-ideal")
# beyond the paper, every controller: the n-DOF law on a derived model (tvadapt.experiments._filling_arm)
BEYOND_SCENARIOS: tuple[str, ...] = ("filling-arm",)


def have_robot_data() -> bool:
    """example-robot-data (the 'urdf' extra) is installed: the Panda's URDF for panda-pick-place (tvadapt.experiments._pick_place)."""
    import importlib.metadata as md
    try:
        md.distribution("example-robot-data")
    except md.PackageNotFoundError:
        return False
    return True


if have_robot_data():
    BEYOND_SCENARIOS += ("panda-pick-place",)
# (label, base scenario, settings, controllers): variants reported beside the paper's runs
VARIANTS: tuple[tuple[str, str, dict, tuple[str, ...]], ...] = (
    # the paper's robust law (22) as it states it, switching with sgn: the built-in robust controller is designed, and
    # its design chose a boundary layer, which (22) does not have; claims 1 and 2 are about (22)
    ("paper-single-link-22", "paper-single-link", {"controllers.robust.boundary_layer": 0.0, "name": "paper-single-link-22"},
     (ROBUST,)),
    # the hardware's one-sample computation delay, same gains (designed without it, but held to still run with one more
    # sample: its margin run) but the declared c_r: the Taylor law's r = 2 bounds |d''|, which the delayed
    # loop's torque jumps raise to 3.5e5 (tvadapt's check along the run) over the design's 2.4e5: 5e5 declared
    ("paper-two-link-delay1", "paper-two-link", {"loop.delay": 1, "name": "paper-two-link-delay1",
                                                "control.gains.disturbance_derivative_bound": [5.0e5]}, (TAYLOR,)),
    # the controller at every RK4 substep, as the paper's continuous-time analysis assumes
    ("paper-single-link-continuous", "paper-single-link", {"loop.mode": "continuous", "name": "paper-single-link-continuous"},
     (TAYLOR,)),
)

# beyond the paper: the same closed loops with MuJoCo integrating the plant (extra 'mujoco'; skipped
# without it). (label, base scenario, settings, built-in run it is compared with, controllers)
_MJ_TWO_LINK = {"plant.simulator": "mujoco", "plant.mjcf": "two-link"}
_MJ_FILLING_ARM = {"plant.simulator": "mujoco", "plant.mjcf": "filling-arm", "plant.mujoco_bodies": {"payload": "m_p"}}
MUJOCO_VARIANTS: tuple[tuple[str, str, dict, str, tuple[str, ...]], ...] = (
    ("paper-two-link-mujoco", "paper-two-link", {**_MJ_TWO_LINK, "name": "paper-two-link-mujoco"}, "paper-two-link",
     (TAYLOR,)),
    ("paper-two-link-ideal-mujoco", "paper-two-link-ideal", {**_MJ_TWO_LINK, "name": "paper-two-link-ideal-mujoco"},
     "paper-two-link-ideal", (TAYLOR,)),
    ("filling-arm-mujoco", "filling-arm", {**_MJ_FILLING_ARM, "name": "filling-arm-mujoco"}, "filling-arm", CONTROLLER_NAMES),
)
if have_robot_data():  # the Panda's own URDF on MuJoCo (tvadapt.models._urdf_mujoco)
    _MJ_PANDA = {"plant.simulator": "mujoco", "plant.mjcf": "from-urdf", "plant.mujoco_bodies": {"payload": "m_p"}}
    MUJOCO_VARIANTS += (("panda-pick-place-mujoco", "panda-pick-place", {**_MJ_PANDA, "name": "panda-pick-place-mujoco"},
                         "panda-pick-place", CONTROLLER_NAMES),)


def have_mujoco() -> bool:
    import importlib.util
    return importlib.util.find_spec("mujoco") is not None


def run_folder(out: Path, scenario_name: str, controller: str, *under: str) -> Path:
    """``OUT/[UNDER/]<name>__<controller>``: the name a checked file-name segment, the folder inside ``out``
    (``tvadapt run --out OUT`` writes one run there)."""
    component(scenario_name, "name")
    component(controller, "controller")
    return inside(out, *under, f"{scenario_name}__{controller}")


def run_dir(out: Path, scenario_name: str, controller: str) -> Path:
    """``OUT/runs/<name>__<controller>``: a reproduce folder's run (:func:`run_folder` under ``runs``)."""
    return run_folder(out, scenario_name, controller, "runs")


def saved_run(sc, controller: str, out: Path):
    """(result, metrics) of a run already saved whole under ``out`` for this very scenario, else None.

    Whole means: ``result.nc`` reads back and matches its checksum, and its stored scenario is
    ``sc`` (a run made with other settings is redone). ``metrics.json`` is (re)written from the
    result when it is missing or differs, since it is a pure function of the result.
    """
    from .._errors import ScenarioError
    from ..simulation._result import load_result
    d = run_dir(out, sc.name, controller)
    if not (d / "result.nc").exists():
        return None
    try:
        result = load_result(d / "result.nc")
    except ScenarioError:
        return None
    if result.scenario != sc or result.controller != controller:
        return None
    metrics = result.metrics()
    text = json.dumps(metrics, indent=2, allow_nan=False) + "\n"
    mpath = d / "metrics.json"
    if not mpath.exists() or mpath.read_text(encoding="utf-8", errors="replace") != text:
        write_text_atomic(mpath, text)
    return result, metrics


def run_and_save(sc, controller: str, out: Path, folder: Path | None = None):
    """Simulate, write ``result.nc`` and ``metrics.json`` (atomically) into ``folder`` (default: :func:`run_dir` of
    ``out``), return (result, metrics, seconds)."""
    t = time.monotonic()
    result = simulate(sc, controller, progress=False)
    seconds = time.monotonic() - t
    metrics = result.metrics()
    d = folder if folder is not None else run_dir(out, sc.name, controller)
    result.to_netcdf(d / "result.nc")
    write_text_atomic(d / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    return result, metrics, seconds


def _scenario_of(args):
    name, settings, _controller, _out, common = args
    sc = load_scenario(name)
    if common:
        sc = with_settings(sc, common)
    if settings:
        sc = with_settings(sc, {tuple(k.split(".")): v for k, v in settings.items()})
    return sc


def _job(args):
    controller, out = args[2], args[3]
    sc = _scenario_of(args)
    done = saved_run(sc, controller, Path(out))
    if done is not None:  # resumed: this run is already saved whole
        return (sc.name, controller), (*done, None)
    return (sc.name, controller), run_and_save(sc, controller, Path(out))


def jobs(out: Path, common=(), only=None):
    for name in PAPER_SCENARIOS:
        for c in CONTROLLER_NAMES:
            if only is None or name in only:
                yield (name, None, c, str(out), list(common))
    for label, base, settings, controllers in VARIANTS:
        if only is None or label in only:
            for c in controllers:
                yield (base, settings, c, str(out), list(common))
    if have_mujoco():
        for label, base, mj_settings, _cmp, controllers in MUJOCO_VARIANTS:
            if only is None or label in only:
                for c in controllers:
                    yield (base, mj_settings, c, str(out), list(common))
    for name in BEYOND_SCENARIOS:
        if only is None or name in only:
            for c in CONTROLLER_NAMES:
                yield (name, None, c, str(out), list(common))


def _remove_stale_temporaries(out: Path) -> None:
    """Temporaries (``.NAME.*.tmp``) left by a run that was killed mid-write; nothing reads them."""
    for p in out.rglob(".*.tmp"):
        try:
            p.unlink()
        except OSError:  # pragma: no cover
            pass


def reproduce(out="out", workers: int | None = None, log=None, settings=(), only=None) -> dict:
    """Run every paper scenario with every controller, check the claims, draw the figures.

    ``settings`` (``KEY=VALUE`` strings) apply to every scenario, e.g. a shorter duration.
    Resumable: a run whose ``result.nc`` is already saved whole for the same scenario is read
    back instead of run again, so a killed ``reproduce`` continues where it stopped.
    ``only`` (scenario or variant names) runs a subset and writes ``summary.md`` only (no
    claims, no figures: they need every run); for quick checks and the kill test.
    ``log``: where the progress goes (default: ``sys.stderr`` as it is when called, not as it was on import).
    """
    log = log or sys.stderr
    out = check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(out)
    workers = workers or min(2, os.cpu_count() or 1)
    if only is not None:
        known = set(PAPER_SCENARIOS) | {v[0] for v in VARIANTS} | {v[0] for v in MUJOCO_VARIANTS} | set(BEYOND_SCENARIOS)
        for name in only:
            if name not in known:
                from .._errors import ScenarioError
                raise ScenarioError(f"--only {name!r}: not a reproduce scenario; allowed: {', '.join(sorted(known))}")
    todo = list(jobs(out, settings, only))
    log.write(f"tvadapt reproduce: {len(todo)} runs on {workers} worker(s) into {out}/\n")
    log.flush()
    from ..models import get_model
    for name in BEYOND_SCENARIOS:  # derive (or load) the models once, before the workers need them
        if only is None or name in only:
            get_model(load_scenario(name).plant_spec.model)
    # every run's scenario and folder checked before any runs: a bad --set (a name that would leave
    # OUT, say) is one error now, not a failure in a worker after other runs were written
    folders: dict = {}
    for job in todo:
        d = run_dir(out, _scenario_of(job).name, job[2])
        if d in folders and folders[d] != job:
            from .._errors import ScenarioError
            raise ScenarioError(f"--set: two runs would share the folder {d} (a name given for every scenario); "
                                f"leave 'name' out of --set")
        folders[d] = job
    runs, seconds = {}, {}
    t_start = time.monotonic()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for i, (key, (result, metrics, sec)) in enumerate(pool.map(_job, todo), 1):
            runs[key] = (result, metrics)
            seconds[key] = sec
            pe = metrics["peak_error_settled"] or metrics["peak_error"]
            when = "already saved, skipped" if sec is None else f"{sec:.1f} s"
            log.write(f"  [{i:2d}/{len(todo)}] {key[0]:<24} {key[1]:<16} peak|e| settled {pe[0]:.2e} rad, "
                      f"{metrics['status']}, {when}\n")
            log.flush()
    if only is not None:
        write_text_atomic(inside(out, "summary.md"), summary(runs, seconds, [], [], time.monotonic() - t_start))
        log.write(f"done in {time.monotonic() - t_start:.0f} s (subset: no claims, no figures): {out}/summary.md\n")
        return runs
    table = claims_mod.evaluate(runs)
    write_text_atomic(inside(out, "claims.json"), json.dumps(table, indent=2, allow_nan=False) + "\n")
    write_text_atomic(inside(out, "claims.md"), claims_mod.to_markdown(table))
    figures = make_figures(runs, inside(out, "figures"), log)
    write_text_atomic(inside(out, "summary.md"), summary(runs, seconds, table, figures, time.monotonic() - t_start))
    for c in table:
        log.write(f"  claim: {c['verdict']:<15} {c['claim']}\n")
    write_report(out, log)
    log.write(f"done in {time.monotonic() - t_start:.0f} s: {out}/report.html, {out}/claims.md, {out}/summary.md, {out}/figures/\n")
    return runs


def write_report(out: Path, log) -> None:
    """``out/report.html``: the folder as one page (tvadapt.report); the runs are saved whatever happens here."""
    from .._errors import ScenarioError
    from ..output.report import report
    try:
        report(out, log=log)
    except ScenarioError as exc:
        log.write(f"  report.html not written: {exc}\n")


def make_figures(runs, fig_dir: Path, log) -> list[str]:
    try:
        from ..output import _figures as P
    except ImportError as exc:  # matplotlib is the 'plot' extra
        log.write(f"  figures skipped: {exc} (pip install 'tvadapt[plot]')\n")
        return []
    fig_dir.mkdir(parents=True, exist_ok=True)
    sl = {c: runs[("paper-single-link", c)][0] for c in CONTROLLER_NAMES}
    sl22 = runs[("paper-single-link-22", ROBUST)][0]  # (22) as the paper states it (sgn): its figures
    tl = runs[("paper-two-link", TAYLOR)][0]
    made = []

    def save(name, fn, *a, **k):
        path = inside(fig_dir, name)
        fn(*a, path=path, **k)
        made.append(name)

    save("fig1_robust_states.png", P.figure_states, sl22, title="Robust control (22): position, velocity, tracking error (cf. paper Fig. 1)")
    save("fig2_inertia_disturbance.png", P.figure_parameters, sl[TAYLOR])
    save("fig3_robust_torque.png", P.figure_torque, sl22, title="Robust control (22): control effort (cf. paper Fig. 3)")
    save("fig4_adaptive_states.png", P.figure_states, sl[TAYLOR],
         title="Adaptive control (25): position, velocity, tracking error (cf. paper Fig. 4)")
    save("fig5_adaptive_torque.png", P.figure_torque, sl[TAYLOR], title="Adaptive control (25): control effort (cf. paper Fig. 5)")
    save("fig7_two_link.png", P.figure_two_link, tl)
    save("fig8_computed_I_d.png", P.figure_computed_I_d, tl)
    save("fig9_estimates.png", P.figure_estimates, tl)
    save("compare_robust_adaptive.png", P.figure_comparison, {ROBUST: sl22, TAYLOR: sl[TAYLOR]},
         title="paper-single-link: robust (22) vs adaptive (25)")
    for name in PAPER_SCENARIOS:
        save(f"controllers_{name}.png", P.figure_controller_bars, {c: runs[(name, c)][1] for c in CONTROLLER_NAMES},
             title=f"{name}: all controllers")
        save(f"compare_{name}.png", P.figure_comparison, {c: runs[(name, c)][0] for c in CONTROLLER_NAMES},
             title=f"{name}: all controllers")
    from . import _filling_arm as filling_arm
    fa = {c: runs[(filling_arm.SCENARIO, c)][0] for c in CONTROLLER_NAMES if (filling_arm.SCENARIO, c) in runs}
    if fa:
        save("filling_arm.png", filling_arm.figure, fa)
    from . import _pick_place as pick_place
    pp = {c: runs[(pick_place.SCENARIO, c)][0] for c in CONTROLLER_NAMES if (pick_place.SCENARIO, c) in runs}
    if pp:
        save("panda_pick_place.png", pick_place.figure, pp)
    return made


def summary(runs, seconds, table, figures, total) -> str:
    lines = ["# tvadapt reproduce", "", f"{len(runs)} runs, {total:.0f} s wall time.", "",
             "| scenario | controller | peak e (rad) | peak e settled (rad) | rms e settled (rad) | peak torque (N m) "
             "| torque variation (N m/s) | peak robust term (N m) | in sets | status | run time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (s, c), (_r, m) in runs.items():
        pes = m["peak_error_settled"] or [float("nan")]
        res = m["rms_error_settled"] or [float("nan")]
        lines.append(f"| {s} | {c} | {m['peak_error'][0]:.2e} | {pes[0]:.2e} | {res[0]:.2e} | "
                     f"{', '.join(f'{x:.1f}' for x in m['peak_torque'])} | {m['torque_variation_per_s'][0]:.3g} | "
                     f"{m['peak_robust_term'][0]:.3g} | {m['estimates_within_sets']} | {m['status']} | "
                     f"{'resumed' if seconds[(s, c)] is None else format(seconds[(s, c)], '.1f')} |")
    lines += mujoco_section(runs)
    from . import _filling_arm as filling_arm
    lines += filling_arm.section(runs, CONTROLLER_NAMES)
    from . import _pick_place as pick_place
    lines += pick_place.section(runs, CONTROLLER_NAMES)
    lines += ["", "## Claims", "", f"{sum(c['verdict'] == 'holds' for c in table)} of {len(table)} hold; see claims.md.", "",
              f"The figures: {len(figures)} in figures/; report.html shows each with its caption."]
    return "\n".join(lines) + "\n"


def mujoco_section(runs) -> list[str]:
    """Beyond the paper: peak errors on the built-in plant against the MuJoCo plant, same loop and law."""
    rows = [(label, cmp, c) for label, _b, _s, cmp, controllers in MUJOCO_VARIANTS for c in controllers
            if (label, c) in runs and (cmp, c) in runs]
    if not rows:
        return []
    out = ["", "## Beyond the paper: the MuJoCo plant", "",
           "The same closed loops with MuJoCo (the MJCF's integrator, RK4, at step = loop.substep) integrating the "
           "shipped MJCF (`two-link`, `filling-arm`) or the Panda's own URDF instead of tvadapt's RK4 on the model; MuJoCo's friction is "
           "its `frictionloss` constraint, not sgn (docs/mujoco.md). Peak error after settling, per joint:", "",
           "| scenario | controller | built-in (rad) | MuJoCo (rad) | MuJoCo / built-in |", "|---|---|---|---|---|"]

    def peaks(key):
        return runs[key][1]["peak_error_settled"] or [float("nan")]

    for label, cmp, c in rows:
        pb, pm = peaks((cmp, c)), peaks((label, c))
        fmt = " / ".join
        out.append(f"| {label} | {c} | {fmt(f'{x:.3e}' for x in pb)} | {fmt(f'{x:.3e}' for x in pm)} | "
                   f"{fmt(f'{m / b:.3f}' for m, b in zip(pm, pb, strict=True))} |")
    return out
