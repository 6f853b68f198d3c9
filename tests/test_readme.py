"""The README's generated parts stay in sync with the code."""
from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_parameter_tables_are_current():
    from ptsmc_core.scenario.builtin import parameter_tables

    text = README.read_text()
    begin, end = "<!-- PARAMETERS:BEGIN -->\n", "<!-- PARAMETERS:END -->"
    assert text[text.index(begin) + len(begin):text.index(end)] == parameter_tables()


def test_two_setup_commands_are_shown():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
