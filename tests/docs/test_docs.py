"""The docs show code that runs: the scripted-test example in docs/simulator.md is the file the suite runs."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_simulator_guide_shows_the_example_that_runs():
    example = (ROOT / "tests/docs/test_scripted_example.py").read_text()
    assert example in (ROOT / "docs/simulator.md").read_text()
