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


def test_the_gap_change_is_the_seen_gain_minus_the_unseen_gain_with_its_interval():
    import pytest

    # seen: the row gains (1, 1, 1) over the baseline; unseen (2, 3, 4): the gap narrows by 2
    change, low, high = results_cf.gap_change(([2, 3, 4], [1, 2, 3]), ([2, 3, 4], [0, 0, 0]))
    assert change == pytest.approx(-2.0)
    # half-width 1.96 * sqrt(0 / 3 + 1 / 3): the seen gains do not vary, the unseen ones have variance 1
    assert (low, high) == pytest.approx((-2.0 - 1.96 / 3 ** 0.5, -2.0 + 1.96 / 3 ** 0.5))


def _write_episodes(out, gains):
    """Evaluation records where each run's goal progress is (0, 1, 3) plus its (seen, unseen) gain (default 0), each a
    number or one per episode."""
    import json

    for row in results_cf.ROWS + results_cf.OBSTRUCTION_ROWS:
        for split, gain in zip(results_cf.SPLITS, gains.get(row.label, (0.0, 0.0))):
            path = out / "eval" / row.key / f"{split}.jsonl"
            path.parent.mkdir(parents=True, exist_ok=True)
            per_episode = gain if isinstance(gain, tuple) else (gain,) * 3
            path.write_text("".join(json.dumps({"goal_progress": v + g}) + "\n"
                                    for v, g in zip((0.0, 1.0, 3.0), per_episode)))


def test_the_paired_table_has_every_variant_against_its_regimes_baseline(tmp_path):
    _write_episodes(tmp_path, {row.label: (0.5, 1.0) for row in results_cf.ROWS if "baseline" not in row.label})
    lines = results_cf.paired_table(results_cf.paired_rows(tmp_path, episodes=3)).splitlines()
    assert len(lines) == 2 + 6 and lines[2].startswith("| IL + speaker augmentation |")
    # every variant: +0.50 on seen, +1.00 on unseen, the gap 0.50 narrower, exactly (constant differences)
    assert all(line.endswith("| +0.50 [+0.50, +0.50] | +1.00 [+1.00, +1.00] | -0.50 [-0.50, -0.50] |")
               for line in lines[2:])


def test_the_note_names_a_narrowing_only_where_the_gap_shrinks(tmp_path):
    _write_episodes(tmp_path, {
        "IL + speaker augmentation": (0.5, 1.0),  # narrows by 0.5, exactly: both splits raised
        "IL + re-rendered counterfactuals": (0.0, 0.2),  # narrows by 0.2
        "IL + counterfactual interpolation": (1.0, 0.0),  # widens
        "IL+RL + speaker augmentation": (0.3, 0.0),  # every IL+RL variant widens the gap
        "IL+RL + re-rendered counterfactuals": (0.1, (-1.0, 1.0, 0.0)),  # widens by 0.1, unseen varies
        "IL+RL + counterfactual interpolation": (0.2, -0.1),
    })
    results = {f"{regime} baseline": {"valid_seen": {"goal_progress": 1.0, "success": 0.2},
                                      "valid_unseen": {"goal_progress": 1.25, "success": 0.1}}
               for regime in ("IL", "IL+RL")}
    text = results_cf.note(results_cf.paired_rows(tmp_path, episodes=3), results)
    assert text.startswith("IL (the baseline's GP gap -0.25 m, SR gap +0.10): + speaker augmentation narrows the GP "
                           "gap most, by 0.50 m (-0.50 [-0.50, -0.50])")
    assert "raising GP on both splits: + speaker augmentation." in text
    assert ("IL+RL (the baseline's GP gap -0.25 m, SR gap +0.10): no variant narrows the GP gap (the smallest "
            "change, + re-rendered counterfactuals: +0.10 [") in text
    assert text.endswith("none raises GP on both splits beyond its interval.")


def test_the_obstruction_rows_are_paired_with_their_own_baseline_and_named_as_the_variants(tmp_path):
    suffix = results_cf.OBSTRUCTED
    _write_episodes(tmp_path, {"IL baseline" + suffix: (1.0, 1.0), "IL + speaker augmentation" + suffix: (1.5, 2.0),
                               "IL + speaker augmentation": (9.0, 9.0)})  # the plain row is not read here
    paired = results_cf.paired_rows(tmp_path, 3, results_cf.OBSTRUCTION_ROWS)
    assert set(paired) == {row.label for row in results_cf.OBSTRUCTION_ROWS if "baseline" not in row.label}
    speaker = paired["IL + speaker augmentation" + suffix]
    assert speaker["baseline"] == "IL baseline" + suffix
    assert speaker["valid_seen"][0] == 0.5 and speaker["valid_unseen"][0] == 1.0 and speaker["gap"][0] == -0.5
    results = {row.label: {s: {"goal_progress": 1.0, "success": 0.1} for s in results_cf.SPLITS}
               for row in results_cf.OBSTRUCTION_ROWS}
    text = results_cf.note(paired, results)
    assert text.startswith("IL (the baseline's GP gap +0.00 m, SR gap +0.00): + speaker augmentation narrows the GP "
                           "gap most, by 0.50 m") and suffix not in text
