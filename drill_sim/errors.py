"""Errors a user can cause, each carrying a one-line message that names the problem."""

from __future__ import annotations


class DrillSimError(Exception):
    """Base of every error drill_sim reports to a user as a single line."""


class ConfigError(DrillSimError):
    """A config file, key or value that cannot be used."""


class ScheduleError(DrillSimError):
    """A command schedule that cannot be used."""


class ExportError(DrillSimError):
    """An export that cannot be written (an unwritable output path, a missing optional package)."""


class CommandError(DrillSimError):
    """A command value (NaN, infinite, negative, beyond limits) that is refused."""


class SolverError(DrillSimError):
    """The implicit step did not converge; carries time, iterations and residual."""

    def __init__(self, time: float, iterations: int, residual: float) -> None:
        super().__init__(
            f"Newton iteration did not converge at t = {time:.6f} s after {iterations} iterations "
            f"(relative residual {residual:.3e}); reduce solver.time_step"
        )
        self.time = time
        self.iterations = iterations
        self.residual = residual
