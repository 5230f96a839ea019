"""What a trial scores: the objective metric, the constraints, and the penalty that joins them.

The objective is a metric of ``metrics.json`` for one controlled joint, written ``NAME[i]``
(``i`` the controlled joint's index, as in metrics.json: ``peak_error_settled[0]`` is link 1) or
as the sweep table's column (``peak_error_settled_joint1``, plant joints numbered from 1).

A trial is feasible when the run finished (status ``ok``, complete), its estimates stayed in
their projection sets (P <= 1 (13) at every sample), and every controlled joint's *command*
stayed within ``loop.torque_limit`` before saturation (``peak_torque_command``; the applied
``peak_torque`` is clipped by the plant and cannot show it). The energy the optimiser minimises
is the metric for a feasible trial and ``PENALTY * (1 + violation)`` for an infeasible one, so
any feasible trial beats any infeasible one and, among infeasible ones, the smaller violation
wins (the search is pulled back towards the feasible region instead of seeing a flat wall).
"""

from __future__ import annotations

import math
import re

from ..._errors import ScenarioError
from ..sweep._execute import PER_CONTROLLED, PER_JOINT

PENALTY = 1e6  # above any error or torque metric a feasible run can have (rad, N m)
FAILED = 1e3  # the violation of a run that did not finish (diverged, invalid, error)


def objective_column(key: str, controlled: list[int], n: int) -> str:
    """The table column of an objective key (``peak_error_settled[0]`` or ``peak_error_settled_joint1``)."""
    m = re.fullmatch(r"([a-z_]+)\[(\d+)\]", key.strip())
    names = PER_CONTROLLED + PER_JOINT
    allowed = f"NAME[i] or NAME_jointJ with NAME one of {', '.join(names)}"
    if m:
        name, i = m.group(1), int(m.group(2))
        if name in PER_CONTROLLED:
            if i >= len(controlled):
                raise ScenarioError(f"--objective {key}: index {i} out of range: {len(controlled)} controlled joint(s)")
            return f"{name}_joint{controlled[i] + 1}"
        if name in PER_JOINT:
            if i >= n:
                raise ScenarioError(f"--objective {key}: index {i} out of range: {n} plant joint(s)")
            return f"{name}_joint{i + 1}"
        raise ScenarioError(f"--objective {key}: unknown metric {name!r}; allowed: {allowed}")
    m = re.fullmatch(r"([a-z_]+)_joint(\d+)", key.strip())
    if m and m.group(1) in names:
        j = int(m.group(2)) - 1
        ok = j in controlled if m.group(1) in PER_CONTROLLED else 0 <= j < n
        if ok:
            return key.strip()
    raise ScenarioError(f"--objective {key!r}: expected {allowed} (a controlled joint)")


def score(row: dict, column: str, controlled: list[int], limit) -> tuple[float, bool, str]:
    """(energy, feasible, why not) of one trial's table row."""
    if row.get("status") != "ok" or not row.get("complete"):
        return PENALTY * (1.0 + FAILED), False, f"run {row.get('status')}: {row.get('message', '')}"[:200]
    why, violation = [], 0.0
    if not row.get("estimates_within_sets"):
        why.append("estimates left their sets")
        violation += 1.0
    for j in controlled if limit else ():
        cmd = row.get(f"peak_torque_command_joint{j + 1}")
        if cmd is None or not math.isfinite(cmd):
            return PENALTY * (1.0 + FAILED), False, "non-finite torque command"
        if cmd > limit[j]:
            why.append(f"joint {j + 1} command {cmd:.4g} > {limit[j]:g} N m")
            violation += cmd / limit[j] - 1.0
    value = row.get(column)
    if value is None or not math.isfinite(value):
        return PENALTY * (1.0 + FAILED), False, f"{column} missing"
    if why:
        return PENALTY * (1.0 + violation), False, "; ".join(why)
    return float(value), True, ""
