"""The export's one error: a controller, a model or an option the C export does not cover (one line)."""

from .._errors import ScenarioError


class ExportError(ScenarioError):
    """What is not supported by the C export, named (a ScenarioError: the command line prints it as one line)."""
