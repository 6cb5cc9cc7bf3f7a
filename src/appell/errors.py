"""Exceptions raised by appell.

Every error a user can fix says what to fix: a :class:`SpecError` lists each
problem of a spec with the path of the offending field, a :class:`BuildError`
carries the compiler's own output.
"""

from __future__ import annotations


class AppellError(Exception):
    """Base class of the errors raised by appell."""


class SpecError(AppellError, ValueError):
    """A spec (TOML file, dict or Python objects) that cannot be used.

    ``problems`` is a list of ``(path, message)`` pairs, one for every problem
    found, e.g. ``("link[1].prismatic.duration", "must be > 0, got 0.0; fix:
    give a positive duration in seconds")``.  ``source`` names where the spec
    came from (a file name) and prefixes the message.  A plain string is taken
    as a single problem without a path.
    """

    def __init__(self, problems, source: str | None = None):
        if isinstance(problems, str):
            problems = [("", problems)]
        self.problems: list[tuple[str, str]] = [(str(p), str(m)) for p, m in problems]
        self.source = source
        super().__init__(self._format())

    def _format(self) -> str:
        lines = [f"{path}: {message}" if path else message for path, message in self.problems]
        prefix = f"{self.source}: " if self.source else ""
        if len(lines) == 1:
            return prefix + lines[0]
        head = f"{prefix}{len(lines)} problems in the spec:"
        return "\n  ".join([head, *lines])


class BuildError(AppellError):
    """Generating, compiling or loading a model failed.

    ``log`` holds the full output of the failing tool (compiler, Cython), so
    nothing the compiler said is lost.
    """

    def __init__(self, message: str, log: str = ""):
        super().__init__(message)
        self.log = log


class IntegrationError(AppellError, FloatingPointError):
    """A run that could not go on (the state became NaN or infinite, the step size fell below its
    floor, the mass matrix stopped being positive definite, too many steps). The message names the
    time and what to do; ``result`` holds the run up to the last output time before (or None), ``t``
    the time it stopped."""

    def __init__(self, message: str, result=None, t: float | None = None):
        super().__init__(message)
        self.result, self.t = result, t


class NameNotFound(AppellError, KeyError):
    """A name (parameter, coordinate, output) that the model does not have; the message lists where the
    right names are. Also a ``KeyError``."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
