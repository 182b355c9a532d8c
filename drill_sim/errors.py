"""Every error drill_sim reports to a user: one root, one subclass per cause.

Each carries a one-line message that names the problem (the key, the entry, the file, the
time), so an edge (the CLI, the ROS nodes) catches :class:`DrillSimError` alone, prints the
message and exits 2; anything else is a bug and keeps its traceback. Subpackages add their own
subclasses beside their code (:class:`drill_sim.io.errors.BagError`,
:class:`drill_sim.cil.scenario.ScenarioError`).
"""

from __future__ import annotations


class DrillSimError(Exception):
    """Base of every error drill_sim reports to a user as a single line."""


class ConfigError(DrillSimError):
    """A config file, key or value that cannot be used."""


class ScheduleError(DrillSimError):
    """A command schedule that cannot be used."""


class CommandError(DrillSimError):
    """A command value (NaN, infinite, negative, beyond limits) that is refused."""


class InstallError(DrillSimError):
    """A data file the install should ship (.msg definitions, stock configs) is not where it looks."""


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


class StaticsError(DrillSimError):
    """No static equilibrium (every run's initial state) was found; carries iterations and residual."""

    def __init__(self, iterations: int, residual: float) -> None:
        super().__init__(
            f"static equilibrium (the initial state) not found after {iterations} Newton iterations "
            f"(relative residual {residual:.3e}): the string has no resting state under this load; "
            "check top_drive.initial_hook_load, bit.initial_standoff and the sections"
        )
        self.iterations = iterations
        self.residual = residual
