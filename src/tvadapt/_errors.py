"""The one exception a user sees: a bad input, named by where it came from."""

from __future__ import annotations


class ScenarioError(ValueError):
    """Bad input: the message names the file or field and what is allowed (one line)."""


class MissingGainError(ScenarioError):
    """A gain (or bound) that a controller needs and that no key gives: the scenario has not been designed for it.

    Its message ends with :data:`DESIGN_HINT` (``tvadapt design`` completes a scenario's gains); ``key`` is the
    message without it, so that a caller that knows the file can name the command in full (:func:`design_hint`)."""

    def __init__(self, key: str, hint: str | None = None):
        self.key = key
        self.hint = DESIGN_HINT if hint is None else hint
        super().__init__(f"{key}{self.hint}")

    def __reduce__(self):  # across processes (a sweep's workers): the key and the hint, not the joined message
        return (MissingGainError, (self.key, self.hint))

    def with_hint(self, hint: str) -> MissingGainError:
        """The same error with ``hint`` (e.g. :func:`design_hint` of the scenario's file) in place of the generic one."""
        return MissingGainError(self.key, hint)


DESIGN_HINT = "; `tvadapt design SCENARIO --out DESIGNED.toml` designs the controllers' gains from the plant and the motion (docs/design.md)"


def design_hint(where: str) -> str:
    """:data:`DESIGN_HINT` with the scenario's file (or built-in name) in the command."""
    import shlex
    if not where or where in ("scenario", "--set", "scenario_for"):
        return DESIGN_HINT
    from pathlib import PurePath
    stem = PurePath(where).stem if where.endswith(".toml") else where
    return DESIGN_HINT.replace("SCENARIO --out DESIGNED.toml", f"{shlex.quote(where)} --out {shlex.quote(stem + '-designed.toml')}")


class BoundExceededWarning(UserWarning):
    """A run's true signal exceeds a declared derivative bound c_p or c_r (tvadapt.simulation._bounds)."""
