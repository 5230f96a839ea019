#!/usr/bin/env python3
"""`make mutate`: mutmut over the modules whose errors would be silent, each with the part of the suite that tests it.

For each module below, a scratch folder build/mutate/<module> holds links to src/ and tests/ and a pyproject.toml with
the module's [tool.mutmut] section (only_mutate: that module; the test files: its part of the suite; string mutations
off: they change messages, not results). ``mutmut run`` (one worker: the machine is shared) copies src/ into the
scratch folder's mutants/, mutates the module there (never the work tree) and runs, per mutant, the tests that
executed the mutated function. Then the counts per module (mutants generated, killed, survived, timeouts, no tests)
and every survivor are written to build/mutate/report.md; docs/testing.md keeps the reviewed report, each survivor
killed by a test or explained as equivalent.

    python tools/mutate.py                     # every module below
    python tools/mutate.py experiments/_claims.py experiments/design/_rule.py
    python tools/mutate.py --sample 150 --seed 1 models/_urdf_chain.py    # a seeded random sample of each module's mutants
    python tools/mutate.py --survivors --sample 150 --seed 1 models/_urdf_chain.py   # its survivors again, after new tests

With ``--sample N`` the mutants are generated (and the stats run made) by a ``mutmut run`` for no mutant, then N of them
drawn at random (``random.Random(seed).sample`` of the sorted names) are run by name; the report says so, and its counts
are of the sample. ``--survivors`` (with the same module, sample and seed) runs the last run's survivors again, after
new tests, in a scratch folder of their own, ``<module>-again`` (mutmut's stats collected afresh there: in the first
folder a changed test file makes mutmut forget every verdict its tests reach); the counts are then the first run's
verdicts with the survivors' replaced, valid while the tests were only added to in between.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRATCH = ROOT / "build" / "mutate"

# module (under src/tvadapt) -> the tests that check it. Modules numba compiles (equations/, models/_recursive.py, the
# kernel) are not here: numba cannot compile mutmut's trampolines (tried on equations/_taylor.py: the kernel's compile
# fails in the stats run, numba's fold_arguments assertion; docs/testing.md)
MODULES = {
    "experiments/_claims.py": ["tests/test_claims.py", "tests/test_claims_verdicts.py"],
    "experiments/design/_rule.py": ["tests/test_rule.py"],
    "experiments/design/_margin.py": ["tests/test_design.py", "tests/test_design_margin_truth.py"],
    "experiments/_margins.py": ["tests/test_robustness_margins.py", "tests/test_margins_search_truth.py"],
    "models/_urdf_chain.py": ["tests/test_urdf_chain.py", "tests/test_urdf_chain_truth.py"],
    "controllers/_build.py": ["tests/test_controller.py", "tests/test_law_variants.py", "tests/test_build_truth.py"],
    "export/_emit.py": ["tests/test_export.py", "tests/test_export_reference.py", "tests/test_emit_truth.py"],
}

# what a module's tests read beside src/ and tests/ (copied into mutmut's mutants/ folder with them): test_export.py
# compiles examples/c/main.c and runs its README's commands
ALSO_COPY = {"export/_emit.py": ["examples"]}

STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped", 36: "timeout",
          -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout", -11: "segfault", -9: "segfault", None: "not checked"}


def config(module: str, tests: list[str]) -> str:
    also = ALSO_COPY.get(module)
    return "\n".join([
        "[tool.mutmut]",
        'source_paths = ["src"]',
        *([f"also_copy = {json.dumps(also)}"] if also else []),
        f'only_mutate = ["src/tvadapt/{module}"]',
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}",
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:randomly", "-q", "-x"]',
        'disable_mutation_types = ["string"]',
        "use_git_change_detection = false",
        "",
    ])


SURVIVED = (0, 5, 33)  # mutmut's exit codes of a survivor and of a mutant no test reached


def run(module: str, tests: list[str], sample: int | None = None, seed: int = 0, again: bool = False) -> dict:
    slug = module.replace("/", "__").removesuffix(".py")
    first = SCRATCH / slug
    d = SCRATCH / (slug + "-again") if again else first
    d.mkdir(parents=True, exist_ok=True)
    for name in ("src", "tests", *ALSO_COPY.get(module, [])):
        link = d / name
        if not link.exists():
            link.symlink_to(ROOT / name)
    (d / "pyproject.toml").write_text(config(module, tests))
    mutmut = Path(sys.executable).with_name("mutmut")
    meta = d / "mutants" / "src" / "tvadapt" / (module + ".meta")

    def codes() -> dict:
        return json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}

    def mutmut_run(log, names: list[str]) -> None:
        subprocess.run([str(mutmut), "run", "--max-children", "1", *names], cwd=d, stdout=log, stderr=subprocess.STDOUT, check=False)

    first_meta = first / "mutants" / "src" / "tvadapt" / (module + ".meta")
    before = json.loads(first_meta.read_text())["exit_code_by_key"] if again and first_meta.exists() else {}
    t0 = time.monotonic()
    chosen = None
    with open(d / "run.log", "w") as log:
        if sample is not None:
            mutmut_run(log, ["no-such-mutant"])  # generate and collect the stats only: a filter that matches no mutant stops there
            every = sorted(codes())
            chosen = sorted(random.Random(seed).sample(every, min(sample, len(every))))
        if again:  # the first run's survivors only, in a folder of their own (its stats collected afresh, with today's tests)
            names = [k for k in (chosen if chosen is not None else sorted(before)) if before.get(k) in SURVIVED]
            if names:
                mutmut_run(log, names)
        else:
            mutmut_run(log, chosen or [])
    seconds = time.monotonic() - t0
    result = codes()
    population = len(result)
    if again:  # the first run's verdicts, the survivors' replaced by the run again (tests were only added in between)
        result = {k: (result.get(k) if v in SURVIVED else v) for k, v in before.items()}
    if chosen is not None:
        result = {k: result[k] for k in chosen}
    status = {k: STATUS.get(v, "suspicious") for k, v in result.items()}
    survivors = sorted(k for k, s in status.items() if s in ("survived", "no tests"))
    diffs = {}
    for k in survivors:
        out = subprocess.run([str(mutmut), "show", k], cwd=d, capture_output=True, text=True, check=False)
        diffs[k] = "\n".join(line for line in out.stdout.splitlines() if line.startswith(("+", "-")) and not line.startswith(("+++", "---")))
    return {"module": module, "tests": tests, "seconds": seconds, "counts": dict(Counter(status.values())),
            "generated": population, "checked": len(status), "sample": None if chosen is None else {"size": len(chosen), "seed": seed},
            "again": again, "survivors": diffs}


def _seconds(r: dict) -> str:
    if r.get("first_seconds") is not None:
        return f"{r['first_seconds']:.0f} + {r['seconds']:.0f} (survivors again)"
    return f"{r['seconds']:.0f}"


def report(results: list[dict]) -> str:
    lines = ["# mutmut report (tools/mutate.py)", "",
             "| module | tests | generated | checked | killed | survived | no tests | timeout | seconds |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        c = r["counts"]
        checked = str(r.get("checked", r["generated"])) + (f" (random sample, seed {r['sample']['seed']})" if r.get("sample") else "")
        lines.append(f"| {r['module']} | {', '.join(Path(t).name for t in r['tests'])} | {r['generated']} | {checked} | {c.get('killed', 0)} | "
                     f"{c.get('survived', 0)} | {c.get('no tests', 0)} | {c.get('timeout', 0)} | {_seconds(r)} |")
    for r in results:
        lines += ["", f"## Survivors in {r['module']}", ""]
        for k, diff in r["survivors"].items():
            lines += [f"### {k}", "", "```diff", diff, "```", ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    sample, seed, again, rest = None, 0, False, []
    it = iter(argv)
    for a in it:
        if a == "--survivors":
            again = True
        elif a in ("--sample", "--seed"):
            v = next(it, "")
            if not v.isdigit():
                print(f"mutate: {a} needs a non-negative integer, got {v!r}", file=sys.stderr)
                return 2
            sample, seed = (int(v), seed) if a == "--sample" else (sample, int(v))
        else:
            rest.append(a)
    chosen = rest or list(MODULES)
    unknown = [m for m in chosen if m not in MODULES]
    if unknown:
        print(f"mutate: unknown module(s) {', '.join(unknown)}; known: {', '.join(MODULES)}", file=sys.stderr)
        return 2
    os.environ["TVADAPT_CACHE_DIR"] = str(SCRATCH / "cache")  # the mutants' compiled code never in the user's cache
    for m in chosen:
        r = run(m, MODULES[m], sample, seed, again)
        print(f"mutate: {m}: {r['generated']} mutants, {r['checked']} checked, {r['counts']}, {r['seconds']:.0f} s", flush=True)
        # the report keeps every module's latest result (read again here: another `make mutate` may have written since)
        earlier = SCRATCH / "report.json"
        before = json.loads(earlier.read_text()) if earlier.exists() else []
        if again:  # the first run's time kept beside the survivors' run
            r["first_seconds"] = next((x.get("first_seconds", x["seconds"]) for x in before if x["module"] == m), None)
        results = [x for x in before if x["module"] != m] + [r]
        results.sort(key=lambda x: list(MODULES).index(x["module"]))
        (SCRATCH / "report.md").write_text(report(results))
        (SCRATCH / "report.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"mutate: report in {SCRATCH / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
