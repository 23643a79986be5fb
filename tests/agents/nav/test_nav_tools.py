"""tools/bench_rl.py and tools/results_nav.py: their command lines (the tools themselves run at full size by hand)."""

import importlib.util
import sys
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parents[3] / "tools"


def tool(name):
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_bench_rl_explains_itself(capsys):
    with pytest.raises(SystemExit) as exit_:
        tool("bench_rl").main(["--help"])
    assert exit_.value.code == 0 and "--workers" in capsys.readouterr().out


def test_results_nav_lists_one_training_command_per_trained_row(tmp_path, capsys):
    results_nav = tool("results_nav")
    results_nav.main(["--dry-run", "--config", "tiny", "--out", str(tmp_path)])
    commands = capsys.readouterr().out.strip().splitlines()
    assert len(commands) == sum(1 for row in results_nav.ROWS if row.run) == 9
    assert any("--modality vision" in c for c in commands) and any("trpo" in c for c in commands)
    assert any(f"--init {tmp_path}/runs/il_student/checkpoint.pt" in c for c in commands)
    assert any("--forcing student" in c for c in commands) and any("--forcing teacher" in c for c in commands)
