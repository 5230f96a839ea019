"""A designed controller as dependency-free C (``tvadapt export``): docs/export.md.

:func:`export_controller` writes ``<prefix>.h`` and ``<prefix>.c`` for a scenario's controller; :mod:`._emit` builds
them, :mod:`._c_model` translates the model's regressors, ``law.c`` is the law, ``tvadapt.simulation._iosys`` is the
python-control system of a controller (``Controller.to_iosys``).
"""

from ._emit import ExportedC, c_prefix, export_design
from ._errors import ExportError
from ._write import export_controller

__all__ = ["ExportError", "ExportedC", "c_prefix", "export_controller", "export_design"]
