"""The symbolic builder's error: a bad Lagrangian or chain, named in one line."""

from ..._errors import ScenarioError


class SymbolicError(ScenarioError):
    """A Lagrangian tvadapt cannot turn into a linear-in-parameters model (one line, naming the term)."""
