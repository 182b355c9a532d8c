"""The one exception the io layer raises for a bag it cannot use.

Readers of recordings (the CLI, analysis scripts) want one exception type with a one-line
message that names the path and what is wrong, not a zoo of rosbags/mcap/yaml errors.
"""

from __future__ import annotations


class BagError(Exception):
    """A recording is missing, empty, truncated or holds types this package cannot decode."""
