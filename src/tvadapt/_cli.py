"""The ``tvadapt`` command: thin; parse, load, run, write."""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

from ._errors import ScenarioError
from .controllers._registry import CONTROLLER_NAMES


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2), like every other user error of tvadapt."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {_one_line(message, 300)} (see {self.prog} --help)\n")  # a 5000-digit value: cut


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"tvadapt: warning: {message}", file=sys.stderr)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tvadapt", description="Adaptive control of mechanical systems with time-varying parameters.")
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("reproduce", help="reproduce the paper's results into a folder")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.add_argument("--workers", type=int, default=None, help="parallel runs (default: 2 or the cores)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key in every scenario (e.g. loop.duration=2)")
    r.add_argument("--only", action="append", default=None, metavar="SCENARIO",
                   help="run only this scenario's runs (repeatable); writes summary.md, no claims or figures")
    r = sub.add_parser("run", help="run one scenario (a built-in name or a TOML file)")
    r.add_argument("scenario")
    r.add_argument("--controller", default=None, help=", ".join(CONTROLLER_NAMES))
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. loop.delay=1")
    r.add_argument("--out", default=None, metavar="DIR", help="write metrics.json, result.nc and summary.png into DIR/<scenario>__<controller>/")
    r.add_argument("--json", action="store_true", help="print every metric as JSON instead of the short table")
    w = sub.add_parser("sweep", help="run a scenario over a grid or random samples of its keys into a resumable table",
                       description="Sweep scenario keys (see docs/sweeps.md). Running the same command again resumes.")
    w.add_argument("scenario")
    w.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="values of a key, every combination with the other --grid keys (lists in brackets: Kv=[500.0],[800.0])")
    w.add_argument("--random", action="append", default=[], metavar="KEY=LO:HI[:log]",
                   help="a key drawn in [LO, HI] (Latin hypercube of --samples points; integer LO, HI draw integers)")
    w.add_argument("--samples", type=int, default=0, help="number of random points (with --random)")
    w.add_argument("--seed", type=int, default=0, help="seed of the random points (default 0)")
    w.add_argument("--controller", action="append", default=[], metavar="NAME",
                   help="controller(s) to run at every point (repeat or comma-separate; default: the scenario's)")
    w.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change the base scenario first")
    w.add_argument("--workers", type=int, default=None, help="local worker processes (default: 2 or the cores)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this Dask scheduler (e.g. tcp://host:8786) instead")
    w.add_argument("--out", required=True, help="folder of the sweep: manifest, table runs.csv, summary.md, figures/")
    w.add_argument("--no-figures", action="store_true", help="skip the figures")
    t = sub.add_parser("tune", help="tune a controller's gains automatically (differential evolution on the sweep machinery)",
                       description="Choose gains that minimise a metric subject to the torque limit before saturation, the "
                                   "estimates in their sets and a finished run (see docs/tuning.md). Running the same command again resumes.")
    t.add_argument("scenario")
    t.add_argument("--controller", action="append", default=[], metavar="NAME",
                   help="the controller; several (comma-separated or repeated) or 'all': each tuned with the same budget, "
                        "side by side (default: the scenario's)")
    t.add_argument("--objective", default="peak_error_settled[0]", metavar="KEY",
                   help="metric to minimise: NAME[i] (i-th controlled joint) or a sweep-table column (default: peak_error_settled[0])")
    t.add_argument("--budget", type=int, default=200, metavar="N", help="trials per controller (default 200)")
    t.add_argument("--population", type=int, default=None, metavar="N", help="trials per generation (default 16)")
    t.add_argument("--workers", type=int, default=1, help="local worker processes (default 1: trials run in this process)")
    t.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the trials on this Dask scheduler instead")
    t.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change the base scenario first")
    t.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    t.add_argument("--fix", action="append", default=[], metavar="NAME",
                   help="keep these variables (names or glob patterns, comma-separated) at the scenario's values, e.g. lookahead")
    t.add_argument("--out", required=True, help="folder: tune.json, trials.csv, best.toml, summary.md, figures/")
    t.add_argument("--no-figures", action="store_true", help="skip the figures")
    dz = sub.add_parser("design", help="complete a scenario's controllers from its plant, limits and sensing (docs/design.md)",
                        description="Design the controllers of SCENARIO (its controller part may be partial or absent): sets and "
                                    "bounds from the scenario, T, p, r and the rule by the study's recommendation, the gains rule, then "
                                    "refinement within the budget under the torque limit, the sets and the margin runs (docs/design.md).")
    dz.add_argument("scenario")
    dz.add_argument("--controller", action="append", default=[], metavar="NAME",
                    help="the controller(s) to design (comma-separated or repeated, or all; default: the scenario's)")
    dz.add_argument("--budget", type=int, default=200, metavar="N", help="designs per controller, each one run and three margin runs "
                         "(default 200; 0: the rule's design alone)")
    dz.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    dz.add_argument("--seed", type=int, default=0, help="the search's seed (default 0)")
    dz.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change the scenario first")
    dz.add_argument("--out", required=True, metavar="FILE.toml", help="the designed scenario (written atomically)")
    dz.add_argument("--no-margins", action="store_true", help="without the margin runs (to measure what they cost; not a design to ship)")
    dz.add_argument("--tool", metavar="LINK", default=None,
                    help="score each design by this URDF link's position error after settling (m) instead of the joints' errors")
    dz.add_argument("--disturbance-order", type=int, default=None, metavar="R",
                    help="r, the disturbance polynomial's terms, instead of the study's recommendation (3)")
    t = sub.add_parser("separation", help="where the polynomial terms pay: the Taylor law against equally tuned ablations, per case",
                       description="Tune taylor-adaptive and the ablations with the same budget on each sep-* case; write the "
                                   "ratios of their peak errors (docs/tuning.md). Running the same command again resumes.")
    t.add_argument("--budget", type=int, default=200, metavar="N", help="trials per controller and case (default 200)")
    t.add_argument("--population", type=int, default=None, metavar="N", help="trials per generation (default 16)")
    t.add_argument("--only", action="append", default=None, metavar="CASE", help="only these cases (comma-separated or repeated)")
    t.add_argument("--workers", type=int, default=1, help="local worker processes (default 1: trials run in this process)")
    t.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the trials on this Dask scheduler instead")
    t.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    t.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change every case's scenario first")
    t.add_argument("--out", default="out/separation", help="folder (default out/separation)")
    t.add_argument("--no-figures", action="store_true", help="skip the figures")
    st = sub.add_parser("study", help="the study of the interval T, the orders p and r and the boundary rule: sweeps, maps, summary",
                        description="Run (or resume) the study's sweeps and draw its maps (see docs/recommendation.md).")
    st.add_argument("--only", action="append", default=None, metavar="NAME,...",
                    help="only these sub-studies: single-link, two-link, two-link-delay, filling-arm, or VARIANT__RULE (repeat or comma-separate)")
    st.add_argument("--workers", type=int, default=None, help="local worker processes (default: 2 or the cores)")
    st.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change every variant's scenario (e.g. loop.duration=5)")
    st.add_argument("--out", default="out/study", help="the study's folder (default: out/study)")
    st.add_argument("--no-figures", action="store_true", help="skip the maps")
    r = sub.add_parser("robustness", help="run the fault matrix (noise, quantisation, delay, dropouts, saturation, ...) per controller")
    r.add_argument("scenario")
    r.add_argument("--controller", action="append", default=None, help="a controller (repeatable; default: all)")
    r.add_argument("--out", default="robustness", help="folder for SCENARIO.md and SCENARIO.json (default: robustness)")
    r.add_argument("--workers", type=int, default=None, help="parallel runs (default: 2 or the cores)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. loop.duration=5")
    r.add_argument("--margins", nargs="?", const="8", default=None, metavar="MAX_DELAY",
                   help="instead of the fault matrix: the largest delay (0..MAX_DELAY samples, default 8) and the slowest slew "
                        "limit each controller survives, with its own design, lookahead and lower gains (SCENARIO-margins.md)")
    r.add_argument("--gain-factors", default=None, metavar="F,...",
                   help="with --margins: bandwidth factors 0 < f <= 1 of the lower-gain designs (default 0.5,0.25,0.125)")
    r.add_argument("--tolerance", default=None, metavar="RAD",
                   help="with --margins: a run survives only if its peak tracking error after settling is at most RAD too")
    rp = sub.add_parser("report", help="a reproduce, sweep, tune or study folder as one self-contained HTML page",
                        description="Render DIR (recognised by its manifest) as one HTML page with every figure embedded (docs/report.md).")
    rp.add_argument("folder", metavar="DIR")
    rp.add_argument("--out", default=None, metavar="FILE", help="the page to write (default: DIR/report.html)")
    v = sub.add_parser("verify", help="check result files: readable, checksum matches; print what made them")
    v.add_argument("files", nargs="+", metavar="RESULT.nc")
    sub.add_parser("list", help="list built-in scenarios and controllers")
    x = sub.add_parser("export", help="the scenario's controller as dependency-free C99: a header and a source (docs/export.md)")
    x.add_argument("scenario")
    x.add_argument("--controller", default=None, help="one of " + ", ".join(CONTROLLER_NAMES) + " (default: the scenario's)")
    x.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. control.gains.Kv=[900.0]")
    x.add_argument("--prefix", default=None, help="the C names' prefix (default: scenario_controller)")
    x.add_argument("--out", required=True, help="folder for <prefix>.h and <prefix>.c")
    sub.add_parser("compile", help="compile tvadapt's kernel and the built-in models into the cache now (else on first use)")
    s = sub.add_parser("scenario", help="scenario files")
    ss = s.add_subparsers(dest="action", required=True)
    sh = ss.add_parser("show", help="print a built-in scenario as TOML")
    sh.add_argument("name")
    b = sub.add_parser("bounds", help="residue bounds (5)/(9) and (7) for c_p, T and p")
    b.add_argument("--c", type=float, required=True, help="c_p = sup|f^(p)|")
    b.add_argument("--T", type=float, required=True, help="interval length T in s")
    b.add_argument("--p", type=int, required=True, help="order p (number of Taylor coefficients)")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    import warnings
    if not args.debug:
        warnings.showwarning = _one_line_warning
    try:
        _check_arguments(args)
        return _dispatch(args)
    except ScenarioError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"tvadapt: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # what the checks before the work cannot foresee: a full disk, a folder gone meanwhile
        if args.debug:
            traceback.print_exc()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"tvadapt: error: {_one_line(where + (exc.strerror or str(exc)))}", file=sys.stderr)
        return 2
    except RecursionError:  # an input nested deeper than a reader allows (every reader tvadapt knows checks first)
        if args.debug:
            traceback.print_exc()
        print("tvadapt: error: an input is nested too deeply to read (tables, lists or quotes thousands of levels deep)",
              file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except KeyboardInterrupt:
        print("tvadapt: interrupted", file=sys.stderr)
        return 130


MAX_MESSAGE = 1000  # characters of an error line: a longer one is cut (its start names the field)


def _one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    text = " ".join(text.split("\n"))
    if len(text) <= limit:
        return text
    tail = f"... ({len(text)} characters)"
    return text[:limit - len(tail)] + tail


def _check_arguments(args) -> None:
    """Every output path and --workers, before any work starts (a design must not run for minutes, then fail to
    write): folders for --out of run/sweep/tune/study/separation/robustness/reproduce/export, files for design and
    report; --workers capped at the cores."""
    from ._paths import check_out, check_out_file
    from ._resources import cap_workers
    if getattr(args, "workers", None) is not None and args.workers >= 1:  # below 1: each command's own message
        args.workers = cap_workers(args.workers)
    out = getattr(args, "out", None)
    if args.command == "design":
        check_out_file(args.out)
    elif args.command == "report":
        if args.out is not None:
            check_out_file(args.out)
        elif Path(args.folder).is_dir():  # else the report says what DIR must be
            check_out_file(Path(args.folder) / "report.html")
    elif out is not None and args.command != "verify":
        check_out(out)
    if args.command == "export" and args.prefix is not None:
        from ._paths import MAX_BYTES
        if len(args.prefix.encode()) + 2 > MAX_BYTES:
            raise ScenarioError(f"--prefix: {len(args.prefix.encode())} bytes; at most {MAX_BYTES - 2} (it names "
                                "<prefix>.h and <prefix>.c)")


def _dispatch(args) -> int:
    if args.command == "reproduce":
        from .experiments._reproduce import reproduce
        if args.workers is not None and args.workers < 1:
            raise ScenarioError(f"--workers: must be an integer >= 1, got {args.workers}")
        reproduce(args.out, args.workers, settings=args.set, only=args.only)
        return 0
    if args.command == "export":
        return _export(args)
    if args.command == "compile":
        from .simulation._warm import warm
        for what, sec in warm().items():
            print(f"  {what}: {sec:.1f} s")
        return 0
    if args.command == "list":
        import tomllib

        from .controllers._registry import CONTROLLER_NAMES, family
        from .scenarios import builtin_names, builtin_text
        print("scenarios:")
        for n in builtin_names():  # the description as the file states it: nothing built, validated or compiled to list it
            print(f"  {n:<24} {tomllib.loads(builtin_text(n)).get('description', '')}")
        print("controllers:")
        for c in CONTROLLER_NAMES:
            print(f"  {c:<24} {family(c).summary}")
        return 0
    if args.command == "scenario":
        from .scenarios import builtin_text
        sys.stdout.write(builtin_text(args.name))
        return 0
    if args.command == "bounds":
        from .equations._taylor import residue_bound, residue_rate_bound
        try:
            d, dd = residue_bound(args.c, args.T, args.p), residue_rate_bound(args.c, args.T, args.p)
        except ValueError as exc:
            raise ScenarioError(f"bounds: {exc}") from None
        print(f"|delta|  <= c T^p / p!         = {d:.6g}   (5), (9)")
        print(f"|delta'| <= c T^(p-1) / (p-1)! = {dd:.6g}   (7)")
        return 0
    if args.command == "run":
        return _run(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "tune":
        from .experiments.tuning import tune
        from .scenarios import scenario
        controller = args.controller or [scenario(args.scenario).controller]
        m = tune(args.scenario, controller, objective=args.objective, budget=args.budget, workers=args.workers,
                 scheduler=args.scheduler, settings=args.set, seed=args.seed, population=args.population, out=args.out,
                 figures=not args.no_figures, fix=args.fix)
        best = [m["best"]] if "best" in m else [r["best"] for r in m["results"].values()]
        return 0 if all(b["feasible"] for b in best) else 1
    if args.command == "design":
        from .experiments.design import design
        rep = design(args.scenario, args.controller or None, budget=args.budget, workers=args.workers, out=args.out,
                     settings=args.set, seed=args.seed, margins=not args.no_margins, disturbance_order=args.disturbance_order,
                     tool=args.tool)
        return 0 if all(r["accepted"] for r in rep["controllers"].values()) else 1
    if args.command == "separation":
        from .experiments._separation import separation
        separation(args.out, budget=args.budget, workers=args.workers, scheduler=args.scheduler, only=args.only, seed=args.seed,
                   population=args.population, settings=args.set, figures=not args.no_figures)
        return 0
    if args.command == "study":
        from .experiments.study import study
        man = study(args.out, only=args.only, workers=args.workers, settings=args.set, figures=not args.no_figures)
        return 0 if all(set(e.get("statuses", {})) <= {"ok"} for e in man["sweeps"] if e["status"] == "done") else 1
    if args.command == "robustness":
        from .experiments._robustness import robustness
        if args.workers is not None and args.workers < 1:
            raise ScenarioError(f"--workers: must be an integer >= 1, got {args.workers}")
        if args.margins is None:
            if args.gain_factors is not None or args.tolerance is not None:
                raise ScenarioError("--gain-factors, --tolerance: only with --margins")
            matrix = robustness(args.scenario, args.controller, args.out, args.workers, settings=args.set)
            return 0 if matrix["all_finite"] else 1
        from .experiments._margins import FACTORS, margins
        max_delay = _integer(args.margins, "--margins")
        tolerance = None if args.tolerance is None else _number(args.tolerance, "--tolerance")
        margins(args.scenario, args.controller, max_delay, FACTORS if args.gain_factors is None else args.gain_factors,
                settings=args.set, out=args.out, tolerance=tolerance)
        return 0
    if args.command == "report":
        from .output.report import report
        report(args.folder, args.out)
        return 0
    if args.command == "verify":
        from .simulation._result import identity, open_result
        for f in args.files:
            a = identity(open_result(f), f)
            print(f"{f}: ok: {a['scenario']} / {a['controller']}, seed {a['seed']}, status {a['status']}, "
                  f"data sha256 {a['data_sha256'][:16]}, tvadapt {a['tvadapt_version']}, numpy {a['numpy_version']}")
        return 0
    raise AssertionError(args.command)  # pragma: no cover


def _integer(text: str, flag: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise ScenarioError(f"{flag}: must be an integer number of samples, got {text!r}") from None


def _number(text: str, flag: str) -> float:
    try:
        return float(text.strip())
    except ValueError:
        raise ScenarioError(f"{flag}: must be a number, got {text!r}") from None


def _export(args) -> int:
    from .export import c_prefix, export_controller
    if args.controller is not None and args.controller not in CONTROLLER_NAMES:
        raise ScenarioError(f"--controller: unknown controller {args.controller!r}; allowed: {', '.join(CONTROLLER_NAMES)}")
    if args.prefix is not None and c_prefix(args.prefix) != args.prefix:
        raise ScenarioError(f"--prefix: must be a C identifier of lower-case letters, digits and _, got {args.prefix!r}")
    words = ["tvadapt", "export", args.scenario] + (["--controller", args.controller] if args.controller else [])
    words += [w for s in args.set for w in ("--set", s)] + (["--prefix", args.prefix] if args.prefix else [])
    ex, h, c = export_controller(args.scenario, args.controller, args.set, args.out, args.prefix, " ".join(words))
    print(f"{h}\n{c}")
    print(f"tvadapt: {ex.prefix}: {ex.n} joint(s), {ex.nc} controlled, {ex.N} estimate(s); "
          f"compile with: cc -std=c99 -O2 -c {c.name}", file=sys.stderr)
    return 0


def _run(args) -> int:
    from .scenarios import scenario
    from .scenarios._io import with_settings
    from .simulation._loop import simulate

    if args.controller is not None and args.controller not in CONTROLLER_NAMES:
        import difflib
        near = difflib.get_close_matches(args.controller, CONTROLLER_NAMES, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ScenarioError(f"--controller: unknown controller {args.controller!r}{hint}; allowed: {', '.join(CONTROLLER_NAMES)}")
    sc = scenario(args.scenario, controller=args.controller)  # that controller's gains complete, the others' need not be
    if args.set:
        sc = with_settings(sc, args.set)
    controller = sc.controller
    t0 = time.perf_counter()
    if args.out:
        from .experiments._reproduce import run_and_save, run_folder
        folder = run_folder(Path(args.out), sc.name, controller)  # checked before the run: a bad name costs no run
        result, metrics, seconds = run_and_save(sc, controller, Path(args.out), folder)
        try:
            result.plot(folder / "summary.png")
        except ImportError:
            print("tvadapt: summary.png not drawn: matplotlib is not installed (pip install 'tvadapt[plot]')", file=sys.stderr)
    else:
        result = simulate(sc, controller)
        metrics = result.metrics()
    if args.json:
        print(json.dumps(metrics, indent=2, allow_nan=False))
    else:
        print(_run_table(sc, controller, result, metrics, time.perf_counter() - t0, args.out), end="")
    if result.status != "ok":
        print(f"tvadapt: run {result.status}: {result.message}", file=sys.stderr)
        return 1
    return 0


def _run_table(sc, controller, result, metrics, seconds, out) -> str:
    """What a person reads of one run: the design's table (per controlled joint), the saturation, where the rest is."""
    from .experiments.design._margin import figures
    from .experiments.design._output import figures_table
    f = figures(result, seconds, metrics)
    names = [f"q{int(j) + 1}" for j in result.design.joints]
    text = f"{sc.name}, {controller}: errors after t = {sc.loop.settle_time:g} s (rad), torques (N m) and torque variation " \
           f"(N m/s) of the controlled joints\n"
    text += figures_table([(controller, f)], names)
    sat = [(n, x) for n, x in zip(names, f.get("saturated_fraction") or [], strict=False) if x]
    if sat:
        text += "  saturated: " + ", ".join(f"{n} {100 * x:.3g}% of samples (command up to {c:.4g} N m)" for (n, x), c in
                                            zip(sat, [c for c, x in zip(f["peak_torque_command"], f["saturated_fraction"],
                                                                        strict=False) if x], strict=False)) + "\n"
    text += "  every metric: --json" + (f" (and {Path(out) / f'{sc.name}__{controller}' / 'metrics.json'})" if out else "") + "\n"
    return text


def _sweep(args) -> int:
    from .experiments.sweep import parse_grid, parse_random, sweep

    grid, rnd = {}, {}
    for item in args.grid:
        key, values = parse_grid(item)
        if key in grid:
            raise ScenarioError(f"--grid {key}: given twice")
        grid[key] = values
    for item in args.random:
        key, axis = parse_random(item)
        if key in rnd:
            raise ScenarioError(f"--random {key}: given twice")
        rnd[key] = (int(axis.lo), int(axis.hi)) if axis.integer else ((axis.lo, axis.hi, "log") if axis.log else (axis.lo, axis.hi))
    controllers = [c.strip() for item in args.controller for c in item.split(",") if c.strip()]
    frame = sweep(args.scenario, grid=grid, random=rnd, samples=args.samples, seed=args.seed, controllers=controllers or None,
                  workers=args.workers, scheduler=args.scheduler, out=args.out, settings=args.set, figures=not args.no_figures)
    return 0 if (frame["status"] == "ok").all() else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
