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


class ExportError(DrillSimError):
    """An export that cannot be written (an unwritable output path, a missing optional package)."""


class CommandError(DrillSimError):
    """A command value (NaN, infinite, negative, beyond limits) that is refused."""


class InstallError(DrillSimError):
    """A data file the install should ship (.msg definitions, stock configs) is not where it looks."""


class LiveServerError(DrillSimError):
    """The live Foxglove server cannot start (address in use, a host that cannot be bound)."""


class SolverError(DrillSimError):
    """A time step failed; carries time, iterations, residual and the physical cause if one was found."""

    def __init__(self, time: float, iterations: int, residual: float, cause: str | None = None) -> None:
        if cause is not None:
            message = f"the step at t = {time:.6f} s failed: {cause}"
        elif iterations == 0:
            message = (f"the effective matrix is not positive definite at t = {time:.6f} s "
                       f"(a negative tangent stiffness); check the configuration's stiffness and load values")
        else:
            message = (f"Newton iteration did not converge at t = {time:.6f} s after {iterations} iterations "
                       f"(relative residual {residual:.3e}); reduce solver.time_step")
        super().__init__(message)
        self.time = time
        self.iterations = iterations
        self.residual = residual
        self.cause = cause


class StaticsError(DrillSimError):
    """No static equilibrium (every run's initial state) was found; the message names why."""
