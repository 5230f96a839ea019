"""What a person reads of a design: a short table of figures, and the commented scenario file."""

from __future__ import annotations

import math


def _g(x, fmt="{:.2e}") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return fmt.format(x)


def figures_table(rows: list[tuple[str, dict | None]], joint_names: list[str]) -> str:
    """Per run and controlled joint: peak and RMS error after settling, peak torque, torque variation; status, sets, time."""
    w = max([14] + [len(label) for label, _ in rows])
    head = f"  {'run':<{w}} {'joint':<6} {'peak err':>9} {'RMS err':>9} {'peak tau':>9} {'tau var':>9}  {'status':<8} {'in sets':<7} {'time':>6}"
    lines = [head, "  " + "-" * (len(head) - 2)]
    for label, f in rows:
        if f is None:
            lines.append(f"  {label:<{w}} (none)")
            continue
        if f.get("peak_error_settled") is None:
            lines.append(f"  {label:<{w}} {'':<6} {'':>9} {'':>9} {'':>9} {'':>9}  {f.get('status', '?'):<8} "
                         f"{'':<7} {f.get('seconds', 0.0):>5.2f}s  {str(f.get('message', ''))[:80]}")
            continue
        for a, jn in enumerate(joint_names):
            first = a == 0
            lines.append(f"  {label if first else '':<{w}} {jn:<6} {_g(f['peak_error_settled'][a]):>9} {_g(f['rms_error_settled'][a]):>9} "
                         f"{_g(f['peak_torque'][a], '{:.4g}'):>9} {_g(f['torque_variation_per_s'][a], '{:.4g}'):>9}  "
                         + (f"{f['status']:<8} {('yes' if f['estimates_within_sets'] else 'NO'):<7} {f['seconds']:>5.2f}s"
                            if first else ""))
        if f.get("status") != "ok" and f.get("message"):
            lines.append(f"  {'':<{w}} {str(f['message'])[:100]}")
    return "\n".join(lines) + "\n"


def tool_table(rows: list[tuple[str, dict | None]], tool: str) -> str:
    """Per run: the tool link's peak and RMS position error after settling (m), the design's score with --tool."""
    w = max([14] + [len(label) for label, _ in rows])
    lines = [f"  {'run':<{w}} {tool + ' peak':>22} {'RMS':>9}"]
    for label, f in rows:
        if f and "peak_tool_error_settled" in f:
            lines.append(f"  {label:<{w}} {_g(f['peak_tool_error_settled']):>20} m {_g(f['rms_tool_error_settled']):>7} m")
    return "\n".join(lines) + "\n"


def comment(text: str) -> str:
    return "".join(f"# {line}".rstrip() + "\n" for line in text.splitlines())


def insert_before_table(toml_text: str, table: str, text: str) -> str:
    """``text`` (already commented) before the first line of ``[table]`` (or of one of its sub-tables)."""
    lines = toml_text.splitlines(keepends=True)
    for i, line in enumerate(lines):
        s = line.strip()
        if s == f"[{table}]" or s.startswith(f"[{table}."):
            return "".join(lines[:i]) + text + "".join(lines[i:])
    return toml_text + text
