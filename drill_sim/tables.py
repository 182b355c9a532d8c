"""The one plain-text table layout of every command: aligned columns under a dashed rule."""

from __future__ import annotations

from collections.abc import Sequence


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[int] = ()) -> str:
    """``header`` and ``rows`` as aligned columns; columns listed in ``right`` are right-aligned."""
    widths = [max(len(r[c]) for r in (header, *rows)) for c in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            (cell.rjust(width) if c in right else cell.ljust(width)) for c, (cell, width) in enumerate(zip(cells, widths))
        ).rstrip()

    return "\n".join([line(header), line(["-" * width for width in widths]), *(line(r) for r in rows)])
