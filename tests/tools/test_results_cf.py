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


def test_the_gap_change_is_the_seen_gain_minus_the_unseen_gain_with_its_interval():
    import pytest

    # seen: the row gains (1, 1, 1) over the baseline; unseen (2, 3, 4): the gap narrows by 2
    change, low, high = results_cf.gap_change(([2, 3, 4], [1, 2, 3]), ([2, 3, 4], [0, 0, 0]))
    assert change == pytest.approx(-2.0)
    # half-width 1.96 * sqrt(0 / 3 + 1 / 3): the seen gains do not vary, the unseen ones have variance 1
    assert (low, high) == pytest.approx((-2.0 - 1.96 / 3 ** 0.5, -2.0 + 1.96 / 3 ** 0.5))


def test_the_paired_table_has_every_variant_against_its_regimes_baseline(tmp_path):
    import json

    for row in results_cf.ROWS:
        gain = 0.0 if "baseline" in row.label else 0.5
        for split in results_cf.SPLITS:
            unseen_gain = gain * (2 if split == "valid_unseen" else 1)
            path = tmp_path / "eval" / row.run / f"{split}.jsonl"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("".join(json.dumps({"goal_progress": v + unseen_gain}) + "\n" for v in (0.0, 1.0, 3.0)))
    lines = results_cf.paired_table(tmp_path, episodes=3).splitlines()
    assert len(lines) == 2 + 6 and lines[2].startswith("| IL + speaker augmentation |")
    # every variant: +0.50 on seen, +1.00 on unseen, the gap 0.50 narrower, exactly (constant differences)
    assert all(line.endswith("| +0.50 [+0.50, +0.50] | +1.00 [+1.00, +1.00] | -0.50 [-0.50, -0.50] |")
               for line in lines[2:])
