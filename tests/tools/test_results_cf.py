"""tools/results_cf.py: every row and its command, the dry run, the docs section it writes and replaces."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

import results_cf  # noqa: E402


def test_the_dry_run_lists_the_speaker_then_every_row(capsys, tmp_path):
    assert results_cf.main(["--dry-run", "--config", "tiny", "--out", str(tmp_path)]) == ""
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 + 8 and " train speaker " in lines[0]
    assert sum("--counterfactual interp" in x for x in lines) == 2
    assert sum("--counterfactual rerender" in x for x in lines) == 2
    assert sum(f"--augment {tmp_path}/runs/speaker/checkpoint.pt" in x for x in lines) == 2
    assert sum("--rl-weight 5" in x for x in lines) == 4
    assert all("--instruction-style route --forcing student" in x for x in lines[1:])


def test_the_section_is_written_once_and_replaced(tmp_path):
    doc = tmp_path / "results.md"
    doc.write_text("# Results\n\nother tables\n")
    results_cf.write_section(doc, "first")
    results_cf.write_section(doc, "second")
    text = doc.read_text()
    assert text.startswith("# Results\n\nother tables\n") and "second" in text and "first" not in text
    assert text.count(results_cf.BEGIN) == 1


def test_the_note_names_the_row_that_narrows_the_gap_most():
    def r(seen, unseen):
        return {"valid_seen": {"success": seen}, "valid_unseen": {"success": unseen}}

    results = {row.label: r(0.6, 0.3) for row in results_cf.ROWS}
    results["IL + re-rendered counterfactuals"] = r(0.6, 0.5)
    results["IL+RL + counterfactual interpolation"] = r(0.7, 0.6)
    text = results_cf.note(results)
    assert "IL: + re-rendered counterfactuals narrows the SR gap most, 0.30 -> 0.10" in text
    assert "IL+RL: + counterfactual interpolation narrows the SR gap most, 0.30 -> 0.10" in text
