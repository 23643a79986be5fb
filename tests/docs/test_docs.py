"""The docs show code that runs: the scripted-test example in docs/simulator.md is the file the suite runs,
and the README's expert example runs as written."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_simulator_guide_shows_the_example_that_runs():
    example = (ROOT / "tests/docs/test_scripted_example.py").read_text()
    assert example in (ROOT / "docs/simulator.md").read_text()


def test_the_readme_expert_example_runs(capsys):
    readme = (ROOT / "README.md").read_text()
    blocks = [b.split("\n", 1)[1] for b in readme.split("```python")[1:]]
    example = next(b.split("```")[0] for b in blocks if "sample_episode(" in b)
    exec(compile(example, "README.md", "exec"), {})
    assert "GoalProgress(satisfied=3, total=3)" in capsys.readouterr().out
