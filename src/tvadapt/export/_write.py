"""``tvadapt export``: a scenario's controller to ``<prefix>.h`` and ``<prefix>.c`` in a folder (written atomically)."""

from __future__ import annotations

from pathlib import Path

from ._emit import ExportedC, c_prefix, export_design


def export_controller(scenario, controller: str | None = None, settings=(), out: str | Path = ".", prefix: str | None = None,
                      command: str = "") -> tuple[ExportedC, Path, Path]:
    """Export the controller ``controller`` (default: the scenario's) of ``scenario`` (a name, a file or a Scenario)
    with ``settings`` (``KEY=VALUE`` strings, as ``--set``) into ``out``; returns the export and the two paths."""
    from .._files import write_text_atomic
    from ..controllers._build import build_design
    from ..scenarios import scenario as load_scenario
    from ..scenarios._io import with_settings

    sc = load_scenario(scenario, controller=controller)  # that controller's gains complete, the others' need not be
    if settings:
        sc = with_settings(sc, list(settings))
    name = controller or sc.controller
    design = build_design(sc, name, sc.plant)
    ex = export_design(design, prefix or c_prefix(f"{sc.name}_{name}"), command)
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    h, c = d / f"{ex.prefix}.h", d / f"{ex.prefix}.c"
    write_text_atomic(h, ex.header)
    write_text_atomic(c, ex.source)
    return ex, h, c
