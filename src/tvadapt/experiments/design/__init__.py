"""``tvadapt design``: a scenario's controllers completed from its plant, limits and sensing (docs/design.md).

:func:`design` reads a scenario whose controller part may be partial or absent (only the plant,
the loop with its sensing, delay and torque limits, the desired motion and the nominal
parameters are needed), and writes a complete scenario whose controllers are designed:

1. the sizes of every set and bound from what the scenario states (:mod:`._knowledge`, :mod:`._sets`);
2. T, p, r and the boundary rule by the study's recommendation (:mod:`._choice`);
3. the initial design by the gains rule, w0 checked on the exact sampled loop with the delay and
   one more sample of it (:mod:`._rule`, :mod:`._loop`);
4. refinement within the budget (:mod:`._refine`) under the constraints of :mod:`._margin`: the
   command within the torque limits before saturation, the estimates in their sets, and the
   margin runs (one more sample of delay, the parameter sets' centres off by -30% and +30%);
5. the sets checked along the design's run (widened where the estimates reach their edges);
6. the file, written atomically with the design, its figures and the commands in its comments
   (:mod:`._output`).
"""

from __future__ import annotations

import copy
import dataclasses
import shlex
import sys
import time
from pathlib import Path

from ..._errors import ScenarioError
from ...controllers._registry import family
from ._margin import MARGINS, run_figures, score

DEFAULT_BUDGET = 200
MAX_DISTURBANCE_ORDER = 5  # the study measured r = 1-3 (docs/recommendation.md); beyond 5 is a polynomial no sample fixes
_STATEMENTS = ("nominal", "parameter_error", "parameter_rate", "disturbance_bound", "derivative_bound",
               "disturbance_derivative_bound", "friction_sign", "eps", "q_exponent")


def read(scenario, settings=()) -> tuple[dict, str]:
    """The scenario as a plain dict, without validating its controllers (they may be partial); and its label."""
    from ...scenarios import Scenario, builtin_names, builtin_text
    from ...scenarios._io import check_joints_given, parse_set, read_text, set_path, toml_loads
    from ...scenarios._schema import to_dict
    if isinstance(scenario, Scenario):
        data, where = to_dict(scenario), scenario.name
    else:
        s = str(scenario)
        if s in builtin_names():
            text, where = builtin_text(s), s
        elif s.endswith(".toml") or Path(s).exists():
            text, where = read_text(s), s  # a regular file of at most 16 MiB
        else:
            text, where = builtin_text(s), s  # raises with the list of built-in names
        data = toml_loads(text, where)  # syntax, integer size and nesting depth as one-line errors
        check_joints_given(data, where)
        if where == s and s not in builtin_names():  # a file: its URDF paths are relative to it
            from ...scenarios._robot import resolve_paths
            resolve_paths(data, Path(s).parent)
    items = settings.items() if isinstance(settings, dict) else [parse_set(x) for x in settings]
    for path, value in items:
        set_path(data, path.split(".") if isinstance(path, str) else path, value, "--set ")
    return data, where


def machine(data: dict, where: str):
    """(Scenario of the machine part only, the raw [control.gains] statements): plant, loop, control checked, no gains."""
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict
    from ...scenarios._validate import validate
    for key in ("plant", "control"):
        if not isinstance(data.get(key), dict):
            raise ScenarioError(f"{where}: [{key}] needed (the design reads the plant, the loop, the desired motion and the "
                                f"nominal parameters)")
    if data["control"].get("motion"):  # the design reads the motion's signals (its rule, study and knowledge), not a bank
        raise ScenarioError(f"{where}: control.motion: tvadapt design does not take a planner's motion yet (it reads "
                            f"control.desired's signals); design with control.desired, then run with the motion")
    if not data["control"].get("desired"):
        raise ScenarioError(f"{where}: control.desired: needed (one signal per controlled joint)")
    raw = data["control"].get("gains") or {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: control.gains: must be a table")
    bare = copy.deepcopy(data)
    bare["control"]["gains"] = {}
    bare["controllers"] = {}
    bare.pop("controller", None)
    try:
        sc = from_dict(Scenario, bare, where)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    validate(sc, where, only=())
    return sc, raw


def _controllers(spec, data) -> list[str]:
    from ...scenarios._scenario import DEFAULT_CONTROLLER
    from ..tuning import controllers_of
    if spec is None:
        spec = data.get("controller") or DEFAULT_CONTROLLER
    return controllers_of(spec)


def design(scenario, controller=None, budget: int = DEFAULT_BUDGET, workers: int = 1, out=None, settings=(), seed: int = 0,
           log=None, margins: bool = True, disturbance_order: int | None = None, tool: str | None = None) -> dict:
    """Design ``controller`` (a name, ``"a,b"``, a list or ``"all"``; default the scenario's) on ``scenario``.

    ``budget``: designs evaluated per controller (each one run and its three margin runs; 0 = the
    rule's design alone, checked). ``margins=False``: without the margin runs (each design one run; to measure
    what the margin constraint costs: the file and the printed table say it was not held to them).
    ``disturbance_order``: r instead of the recommendation's (the file says so; docs/design.md measures r = 2 against
    r = 3 on the resolver twin).
    ``tool``: a link of a URDF chain plant (``panda_hand_tcp``, say) whose position error after settling (m, forward
    kinematics) scores the designs instead of the joints' largest error (rad): what a pick-and-place task asks of
    an arm, where a shoulder's milliradian moves the tool more than a wrist's.
    Writes the complete scenario to ``out`` (atomically) when given.
    Returns {"data": the designed scenario dict, "text": the file's text, "controllers": {name: report}}.
    """
    from ...scenarios._scenario import DEFAULT_CONTROLLER
    from . import _knowledge as knowledge
    from . import _refine as refine
    from . import _rule as rule
    log = log or sys.stderr
    workers, out = _checked_arguments(budget, workers, out, disturbance_order, log)
    data, where = read(scenario, settings)
    sc, raw = machine(data, where)
    _check_tool(sc, tool)
    names = sorted(_controllers(controller, data), key=lambda c: c != DEFAULT_CONTROLLER)  # the loop filter first, with the default law
    know = knowledge.gather(sc, raw)
    lag = know.delay + rule.sensing_delay(sc.loop)  # the delay the rule's sampled-loop check counts
    ch = _chosen(know, disturbance_order)
    from .._robustness import envelope as robustness_envelope
    envelope = robustness_envelope(_with_tables(sc, data, know, ch))
    tables, notes, original_ok = _starting_tables(data, where, know, ch, lag)
    reports = {}
    # the scenario's own gains, each run before any design changes the loop (the velocity filter chosen with the first)
    befores = {c: run_figures(data, c, tool) if original_ok[c] else None for c in names}
    fixed = False  # the velocity filter, once a controller's search has chosen it
    t_all = time.perf_counter()
    with refine.Pool(workers, MARGINS if margins else (), tool) as pool:
        for c in names:
            reports[c], chose_filter = _design_one(c, data, tables, know, ch, lag, envelope, pool, budget, seed, log, fixed,
                                                   befores[c])
            fixed = fixed or chose_filter
            notes[c] = _note(c, reports[c], ch, know, budget)
    final, text, base = _designed_file(data, tables, names, reports, notes, ch, know, where, budget, seed, out, settings,
                                       margins, disturbance_order, tool)
    _check_loads(text, out, base)
    if out is not None:
        from ..._files import write_text_atomic
        write_text_atomic(out, text)
    _print_figures(names, reports, know, margins, tool, log)
    if out is not None:
        log.write(f"\nwritten {out} ({time.perf_counter() - t_all:.1f} s); reproduce the figures: "
                  + "; ".join(f"tvadapt run {out} --controller {c}" for c in names) + "\n")
    return {"data": final, "text": text, "controllers": reports, "choice": ch, "knowledge": know}


def _checked_arguments(budget, workers, out, disturbance_order, log):
    """(workers, out) of the call, each argument checked (one-line errors naming the option)."""
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 0:
        raise ScenarioError(f"--budget: must be an integer >= 0 (designs per controller), got {budget!r}")
    from ..._resources import MAX_BUDGET
    if budget > MAX_BUDGET:
        raise ScenarioError(f"--budget: at most {MAX_BUDGET} designs per controller, got {budget}")
    if disturbance_order is not None and (isinstance(disturbance_order, bool) or not isinstance(disturbance_order, int)
                                          or not 1 <= disturbance_order <= MAX_DISTURBANCE_ORDER):
        raise ScenarioError(f"--disturbance-order: must be an integer from 1 to {MAX_DISTURBANCE_ORDER} (r, the "
                            f"disturbance polynomial's terms), got {disturbance_order!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"--workers: must be an integer >= 1, got {workers!r}")
    from ..._resources import cap_workers
    workers = cap_workers(workers, log=log) or 1  # never more processes than cores
    if out is not None:
        from ..._paths import check_out_file
        out = Path(out)
        if out.suffix != ".toml":
            raise ScenarioError(f"--out {out}: must be a .toml file (the designed scenario)")
        check_out_file(out)  # a file (not a folder or a device) in a folder that can be written: before the design runs
    return workers, out


def _check_tool(sc, tool) -> None:
    """``--tool``: a link the plant's URDF chain moves."""
    if tool is None:
        return
    links = getattr(sc.plant.model, "link_names", None)
    if links is None:
        from ...scenarios._robot import plant_label
        raise ScenarioError(f"--tool {tool}: the plant's model {plant_label(sc.plant_spec)} has no links to follow (a URDF "
                            "chain has; without --tool the design scores the joints' errors)")
    if tool not in links:
        raise ScenarioError(f"--tool {tool}: not a link the chain moves; allowed: {', '.join(links)}")


def _chosen(know, disturbance_order):
    """T, p, r and the boundary rule by the study's recommendation; r as asked by ``--disturbance-order``."""
    from . import _choice as choice_mod
    ch = choice_mod.choose(know)
    if disturbance_order is not None and disturbance_order != ch.r:
        ch = dataclasses.replace(ch, r=disturbance_order,
                                 why=f"{ch.why}; r = {disturbance_order} as asked (--disturbance-order), not the recommended {ch.r}")
    return ch


def _starting_tables(data, where, know, ch, lag):
    """Every controller's complete table before the design: its own gains if the scenario builds it, else the rule's
    initial design (stated in the file as not designed); returns (tables, notes, whether its own gains build)."""
    from ...controllers._build import effective_gains
    from ...controllers._registry import controller_names
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict, to_dict
    from ...scenarios._validate import validate
    from . import _rule as rule
    tables, notes, original_ok = {}, {}, {}
    for c in controller_names():
        try:
            full = from_dict(Scenario, data, where)
            validate(full, where, only=(c,))
            tables[c] = _plain_table(to_dict(effective_gains(full, c)))
            original_ok[c] = True
            notes[c] = "not designed here: the scenario's own gains"
        except ScenarioError:
            w0c, _ = rule.rule_w0(know.inertia, rule.disturbance_order(c, ch), ch.N, know.Ts, lag, c, know.inertia_range)
            tables[c] = _table(c, know, ch, w0c, rule.LAMBDA_RATIO, data)
            original_ok[c] = False
            notes[c] = f"not designed here: the gains rule's initial design at w0 = {w0c:.4g} rad/s (not run)"
    return tables, notes, original_ok


def _design_one(c, data, tables, know, ch, lag, envelope, pool, budget, seed, log, fixed, before) -> tuple[dict, bool]:
    """Design controller ``c``: the rule's scan, the sets widened along the best design's run, the tuner's search with
    the budget left. Sets ``tables[c]`` (and, with the first controller whose design has it, the loop's velocity
    filter in ``data``); returns its report (of :func:`design`) and whether its search chose the velocity filter."""
    from . import _refine as refine
    from . import _rule as rule
    t0 = time.perf_counter()
    d0, r0 = pool.designs, pool.runs
    limit = know.torque_limit
    r = rule.disturbance_order(c, ch)
    w0_rule, checks = rule.rule_w0(know.inertia, r, ch.N, know.Ts, lag, c, know.inertia_range)
    log.write(f"tvadapt design {c}: {ch.describe(know.Ts) if family(c).taylor_orders else f'r = {r}'}; "
              f"the rule's w0 = {w0_rule:.4g} rad/s (sampled loop checked with delay {lag} "
              f"and one more, sensing included); "
              f"budget {budget} designs\n")

    def make(w0, ratio):
        return _assemble(data, {**tables, c: _table(c, know, ch, w0, ratio, data)})

    best, scan_best = _rule_scan(c, make, w0_rule, envelope, limit, pool, budget, log)
    best, widened = _widen_sets(c, best, envelope, limit, pool)
    left = budget - (pool.designs - d0)
    searched = refine.search(best.data, c, envelope, limit, pool, left, seed=seed, log=log,
                             fix=["velocity_cutoff"] if fixed else []) if left >= refine.POPULATION else []
    for cand in searched:
        if cand.energy < best.energy:
            best = cand
    tables[c] = _plain_table(best.data["controllers"][c])
    if not fixed and "velocity_cutoff" in best.data["loop"]:  # the loop's filter: designed with the first controller
        data["loop"]["velocity_cutoff"] = best.data["loop"]["velocity_cutoff"]
    seconds = time.perf_counter() - t0
    values = best.values if isinstance(best.values, dict) else None
    report = {"accepted": best.accepted, "why": best.why, "energy": best.energy, "before": before,
              "after": best.evaluation["run"], "margins": best.evaluation["margins"], "w0_rule": w0_rule,
              "scan_best": list(scan_best), "widened": widened, "designs": pool.designs - d0, "runs": pool.runs - r0,
              "seconds": seconds, "values": values, "rule_checks": checks[-len(know.inertia):]}
    log.write(f"  {c}: {'accepted' if best.accepted else 'NOT ACCEPTED (' + best.why + ')'}; {report['designs']} designs, "
              f"{report['runs']} runs, {seconds:.1f} s\n")
    return report, values is not None and "velocity_cutoff" in values


def _rule_scan(c, make, w0_rule, envelope, limit, pool, budget, log):
    """The best candidate of the rule's scan (budget 0: the rule's design alone, still evaluated) and its (w0, ratio)."""
    from . import _refine as refine
    from . import _rule as rule
    found = refine.scan(make, c, w0_rule, envelope, limit, pool, budget) if budget > 0 else []
    if not found:
        d = make(w0_rule, rule.LAMBDA_RATIO)
        ev = pool.map([(d, c, envelope)])[0]
        found = [refine.Candidate(*score(ev, limit), d, ev, (w0_rule, rule.LAMBDA_RATIO))]
    best = refine.best_of(found)
    scan_best = best.values
    unit = "m" if pool.tool else "rad"
    log.write(f"  the rule's scan: {len(found)} designs, best {refine._fmt(best.energy, unit)} at w0 = {scan_best[0]:.4g} rad/s, "
              f"Lambda = {scan_best[1]:g} w0{'' if best.accepted else ' (NOT accepted: ' + best.why + ')'}\n")
    return best, scan_best


def _widen_sets(c, best, envelope, limit, pool):
    """The sets checked along the design's run: widened (and the design run again) while its estimates reach their
    edges, at most ``WIDEN_TRIES`` times; returns (the candidate, what was widened)."""
    from . import _refine as refine
    from . import _sets as sets
    widened: list[str] = []
    for _ in range(sets.WIDEN_TRIES):
        d = copy.deepcopy(best.data)
        more = sets.widen(d["controllers"][c], best.evaluation["run"].get("estimate_excursion") or {}, c)
        if not more:
            break
        widened += more
        ev = pool.map([(d, c, envelope)])[0]
        best = refine.Candidate(*score(ev, limit), d, ev, best.values)
    return best, widened


def _designed_file(data, tables, names, reports, notes, ch, know, where, budget, seed, out, settings, margins,
                   disturbance_order, tool):
    """(the designed scenario dict, its file's text, the folder its paths are relative to)."""
    final = _assemble(data, tables)
    final["controller"] = names[0]
    base = out.parent if out is not None else Path.cwd()
    from ...scenarios._robot import relative_paths
    final = copy.deepcopy(final)
    relative_paths(final, base)  # a URDF path relative to the designed file: the two move together
    text = _file_text(final, names, reports, notes, ch, know, where, budget, seed, out, settings, margins, disturbance_order,
                      tool)
    return final, text, base


def _check_loads(text, out, base) -> None:
    """The file must load as a complete scenario, every controller built."""
    from ...scenarios._io import loads
    loads(text, str(out or "designed scenario"), base=base)


def _print_figures(names, reports, know, margins, tool, log) -> None:
    """The figures before and after each design (and of its margin runs), as tables on ``log``."""
    from . import _output as output
    joint_names = [f"q{j + 1}" for j in know.joints]
    for c in names:
        rp = reports[c]
        log.write(f"\n{c}: {'accepted' if rp['accepted'] else 'NOT ACCEPTED: ' + rp['why']}\n")
        rows = [("before", rp["before"]), ("designed", rp["after"])] + [(m, rp["margins"].get(m)) for m in MARGINS if margins]
        log.write(output.figures_table(rows, joint_names))
        if tool:
            log.write(output.tool_table(rows, tool))


def _plain_table(t: dict) -> dict:
    """A gains table without the empty entries (empty means default)."""
    from ...scenarios._io import _drop_empty
    return _drop_empty(copy.deepcopy(t))


def _table(c, know, ch, w0, ratio, data) -> dict:
    """Controller ``c``'s table at ``w0`` and ``Lambda = ratio w0``: the rule's gains, the sets and bounds."""
    from . import _rule as rule
    from . import _sets as sets
    r = rule.disturbance_order(c, ch)
    t = rule.initial_table(c, know, ch, w0, ratio)
    t.update(sets.sets_table(c, know, ch, w0, r))
    if not family(c).adaptive:
        t["friction_sign"] = "dq"  # the friction is known: as the plant has it
        t.pop("gamma", None)
    else:
        t["friction_sign"] = "dqr"  # (25)
    raw = (data.get("control") or {}).get("gains") or {}
    for k in ("eps", "q_exponent"):
        if k in raw:
            t[k] = raw[k]
    return t


def _assemble(data: dict, tables: dict) -> dict:
    """The scenario with every controller's table; the default controller's is the shared [control.gains] (complete)."""
    from ...scenarios._scenario import DEFAULT_CONTROLLER
    d = copy.deepcopy(data)
    d.setdefault("control", {})["gains"] = copy.deepcopy(tables[DEFAULT_CONTROLLER])  # shared: a complete table
    d["controllers"] = {c: copy.deepcopy(t) for c, t in tables.items()}
    return d


def _with_tables(sc, data, know, ch):
    """A runnable scenario (the rule's design of the default controller) to compute the robustness envelope from."""
    from ...scenarios._scenario import DEFAULT_CONTROLLER, Scenario
    from ...scenarios._schema import from_dict
    from . import _rule as rule
    w0, _ = rule.rule_w0(know.inertia, ch.r, ch.N, know.Ts, know.delay + rule.sensing_delay(sc.loop), DEFAULT_CONTROLLER,
                         know.inertia_range)
    t = _table(DEFAULT_CONTROLLER, know, ch, w0, rule.LAMBDA_RATIO, data)
    d = _assemble(data, {DEFAULT_CONTROLLER: t})
    d["controller"] = DEFAULT_CONTROLLER
    return from_dict(Scenario, d, "scenario")


def _note(c, rp, ch, know, budget) -> str:
    f = rp["after"]
    lines = [f"{c}: designed by `tvadapt design` with budget {budget} ({rp['designs']} designs, {rp['runs']} runs, "
             f"{rp['seconds']:.1f} s); {'accepted' if rp['accepted'] else 'NOT ACCEPTED: ' + rp['why']}.",
             f"  the rule's w0 = {rp['w0_rule']:.4g} rad/s; its scan's best w0 = {rp['scan_best'][0]:.4g} rad/s, "
             f"Lambda = {rp['scan_best'][1]:g} w0" + ("; then the tuner's search" if rp["values"] else "") + "."]
    if rp["widened"]:
        lines.append(f"  sets widened along the run (estimates at their edge): {', '.join(rp['widened'])}.")
    if f.get("peak_error_settled"):
        lines.append("  figures: peak error after settling " + ", ".join(f"{x:.3g}" for x in f["peak_error_settled"])
                     + " rad, RMS " + ", ".join(f"{x:.3g}" for x in f["rms_error_settled"]) + " rad, peak command "
                     + ", ".join(f"{x:.4g}" for x in f["peak_torque_command"]) + " N m, torque variation "
                     + ", ".join(f"{x:.4g}" for x in f["torque_variation_per_s"]) + " N m/s.")
    if "peak_tool_error_settled" in f:
        lines.append(f"  {f['tool']}'s position error after settling (the design's score): peak {f['peak_tool_error_settled']:.3g} m, "
                     f"RMS {f['rms_tool_error_settled']:.3g} m.")
    for m, mf in rp["margins"].items():
        if mf.get("peak_error_settled"):
            tool = (f", {mf['tool']} {mf['peak_tool_error_settled']:.3g} m" if "peak_tool_error_settled" in mf else "")
            lines.append(f"  margin run {m}: {mf['status']}, peak error " + ", ".join(f"{x:.3g}" for x in mf["peak_error_settled"])
                         + f" rad{tool}, peak command " + ", ".join(f"{x:.4g}" for x in mf["peak_torque_command"]) + " N m.")
        else:
            lines.append(f"  margin run {m}: {mf.get('status')}: {str(mf.get('message', ''))[:100]}")
    return "\n".join(lines)


def _file_text(final, names, reports, notes, ch, know, where, budget, seed, out, settings=(), margins=True,
               disturbance_order=None, tool=None) -> str:
    from ..._version import __version__
    from ...scenarios._io import dumps
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict
    from ._output import comment, insert_before_table
    sets = [f"{k}={v}" for k, v in settings.items()] if isinstance(settings, dict) else list(settings)
    cmd = (f"tvadapt design {where}" + "".join(f" --set {shlex.quote(x)}" for x in sets)
           + f" --controller {','.join(names)} --budget {budget}" + (f" --seed {seed}" if seed else "")
           + ("" if margins else " --no-margins")
           + (f" --disturbance-order {disturbance_order}" if disturbance_order is not None else "")
           + (f" --tool {tool}" if tool else "")
           + (f" --out {out}" if out is not None else ""))  # every --set: the command re-makes this very file
    head = [f"Designed by `tvadapt design` (tvadapt {__version__}) from {where}:", f"  {cmd}",
            "The controllers' gains, sets and bounds below are the design's; the plant, the loop and the desired",
            "motion are the scenario's. docs/design.md says how each number is made.", "",
            f"Chosen by the study's recommendation (docs/recommendation.md): {ch.describe(know.Ts)};",
            f"  {ch.why}.", f"Sizes of the sets and bounds: {know.sources.get('sizes', '')}.",
            "Design inertia per controlled joint (1 / (M^-1)_aa at q_d(0), nominal parameters): "
            + ", ".join(f"{x:.4g}" for x in know.inertia) + " kg m^2.",
            "Constraints of every design: the command within loop.torque_limit before saturation, the estimates in their",
            "sets, and the margin runs (one more sample of delay; the parameter sets' centres off by -30% and +30%)",
            "still running: inside the envelope, the command within the limit, the error at most 10x the design's."
            if margins else "sets; NOT the margin runs (--no-margins: made to measure what they cost; not a design to ship).",
            *([f"Score of every design: the position error of link {tool} after settling (m, forward kinematics; --tool), not the",
               "joints' largest error."] if tool else []), ""]
    for c in names:
        head += notes[c].splitlines() + [f"  reproduce: tvadapt run {out or 'FILE'} --controller {c}"
                                          f"   (one more sample of delay: add --set loop.delay={know.delay + 1})", ""]
    text = dumps(from_dict(Scenario, final, "designed scenario"))
    from ...controllers._registry import controller_names
    for c in controller_names():
        if c not in names:
            text = insert_before_table(text, f"controllers.{c}", comment(notes[c]))
    return comment("\n".join(head)) + text


__all__ = ["design", "DEFAULT_BUDGET"]
