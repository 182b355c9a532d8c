"""The error the io layer raises for a recording it cannot use.

Readers of recordings (the CLI, analysis scripts) want one exception type with a one-line
message that names the path and what is wrong, not a zoo of rosbags/mcap/yaml errors. It is a
:class:`~drill_sim.errors.DrillSimError`, so every edge reports it like any other user error.
"""

from __future__ import annotations

from drill_sim.errors import DrillSimError


class BagError(DrillSimError):
    """A recording is missing, empty, truncated or holds types this package cannot decode."""
