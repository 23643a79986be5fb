"""The SCoA frame-memory benchmark walks the same episode with and without the memory and prints both figures."""

import importlib.util
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "bench_scoa_views.py"


def test_the_benchmark_walks_the_same_episode_both_ways_and_prints_the_ratio(capsys):
    spec = importlib.util.spec_from_file_location("bench_scoa_views", TOOL)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    tool.main(["--episodes", "1"])
    out = capsys.readouterr().out
    assert "the walks are identical" in out and "ratio baseline / remembered:" in out
    remembered = next(line for line in out.splitlines() if line.startswith("frames remembered"))
    assert "look-ups remembered" in remembered
