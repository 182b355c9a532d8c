"""``python -m drill_sim``: the ``drill-sim`` command."""

from __future__ import annotations

import sys

from drill_sim.cli.main import main

sys.exit(main())
