"""The one exception a user sees: a bad input, named by where it came from."""


class ScenarioError(ValueError):
    """Bad input: the message names the file or field and what is allowed (one line)."""


class BoundExceededWarning(UserWarning):
    """A run's true signal exceeds a declared derivative bound c_p or c_r (tvadapt.simulation._bounds)."""
