"""The one plain-text table layout."""

from __future__ import annotations

from drill_sim.tables import format_table


def test_columns_align_under_a_dashed_rule_and_right_columns_align_right() -> None:
    text = format_table(("name", "f [Hz]"), [("torsional", "0.24"), ("axial", "12.5")], right=(1,))
    assert text.splitlines() == [
        "name       f [Hz]",
        "---------  ------",
        "torsional    0.24",
        "axial        12.5",
    ]


def test_trailing_blanks_are_trimmed() -> None:
    assert format_table(("a", "b"), [("long cell", "")]).splitlines()[2] == "long cell"
