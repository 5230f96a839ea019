"""A designed controller as dependency-free C (``tvadapt export``): docs/export.md.

:func:`export_controller` writes ``<prefix>.h`` and ``<prefix>.c`` for a scenario's controller; :mod:`.emit` builds
them, :mod:`.c_model` translates the model's regressors, ``law.c`` is the law, :mod:`.iosys` is the python-control
system of a controller (``Controller.to_iosys``).
"""

from .emit import ExportedC, c_prefix, export_design
from .errors import ExportError
from .write import export_controller

__all__ = ["ExportError", "ExportedC", "c_prefix", "export_controller", "export_design"]
