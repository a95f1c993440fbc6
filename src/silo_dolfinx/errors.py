"""The errors of this package: a parameter out of range, and a solve that cannot finish."""

from __future__ import annotations

import re

#: Parameters whose command-line flag is not ``--`` and their name with dashes.
FLAGS = {"density": "--rho", "gravity": "--g"}


class RangeError(ValueError):
    """A parameter outside its allowed range, raised before any mesh is built.

    Attributes:
        name: the parameter's name (a dataclass field or ``case_scene`` key).
        value: the value given.
        allowed: the allowed range, in words (e.g. ``"0 < epsilon < 1"``).
        flag: the command-line flag that sets it.
    """

    def __init__(self, name: str, value, allowed: str, flag: str | None = None):
        self.name, self.value, self.allowed = name, value, allowed
        self.flag = flag or FLAGS.get(name, "--" + name.replace("_", "-"))
        super().__init__(f"{name} = {value!r} is out of range: allowed {allowed}")

    def renamed(self, name: str) -> RangeError:
        """The same error for another parameter (e.g. the wall's copy of a bulk parameter)."""
        return RangeError(name, self.value, re.sub(rf"\b{self.name}\b", name, self.allowed))

    def for_command_line(self) -> str:
        """The message with the flag the user typed in place of the parameter's name."""
        return f"{self.flag} = {self.value!r} is out of range: allowed {self.allowed}"


class SolverError(RuntimeError):
    """The nonlinear or linear solve failed (NaN/Inf, linear solver breakdown)."""
