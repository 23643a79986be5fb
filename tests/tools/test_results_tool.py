"""tools/results.py: it plans every row the results table needs, skips finished steps, and keeps the
hand-written text of the document around the tables it writes."""

import argparse
import hashlib
import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def results():
    spec = importlib.util.spec_from_file_location("results_tool", ROOT / "tools" / "results.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _args(out: Path) -> argparse.Namespace:
    return argparse.Namespace(out=str(out), train=4, valid=2, size=64, per_trial=2, episodes=3, subgoal_trials=2,
                              jobs=2)


def test_plan_has_every_row_trained_once_and_evaluated_on_both_splits(results, tmp_path):
    jobs = results.plan(_args(tmp_path))
    trains = {j.name for j in jobs if j.name.startswith("train:")}
    assert trains == {"train:seq2seq", "train:moca", "train:moca_no_dynamic_filters", "train:moca_no_decoupling",
                      "train:moca_no_object_centric", "train:moca_no_colour_swap"}
    evals = [j for j in jobs if j.name.startswith("eval:")]
    assert len(evals) == 2 * len(results.ROWS)
    subgoals = [j for j in jobs if j.name.startswith("subgoals:")]
    assert len(subgoals) == 4 and all("--subgoals" in j.argv for j in subgoals)
    agents = {j.argv[j.argv.index("--agent") + 1] for j in evals}
    assert agents == {"random", "expert", "seq2seq", "moca", "moca-random-instance", "moca-no-obstruction",
                      "seq2seq-oracle-masks", "moca-oracle-masks", "expert-learned-masks"}
    maskgen = next(j for j in jobs if j.name == "maskgen")
    perception_ceiling = [j for j in evals if "expert-learned-masks" in j.argv]
    checkpoint = str(maskgen.done.parent / "checkpoint.pt")
    assert len(perception_ceiling) == 2
    assert all(j.after == ("maskgen",) and j.argv[j.argv.index("--checkpoint") + 1] == checkpoint
               for j in perception_ceiling)
    assert maskgen.after == ("perception", "render")  # it trains on the perception frames too
    names = [j.name for j in jobs]
    for job in jobs:  # every job comes after what it waits for
        assert all(names.index(a) < names.index(job.name) for a in job.after)


def test_an_evaluation_is_done_only_with_enough_episodes(results, tmp_path):
    job = next(j for j in results.plan(_args(tmp_path)) if j.name.startswith("eval:"))
    assert not job.finished()
    job.done.parent.mkdir(parents=True)
    job.done.write_text(json.dumps({"episodes": 2}))
    assert not job.finished()
    job.done.write_text(json.dumps({"episodes": 3}))
    assert job.finished()


def test_a_subgoal_evaluation_is_done_once_its_trials_all_are(results, tmp_path):
    job = next(j for j in results.plan(_args(tmp_path)) if j.name.startswith("subgoals:"))
    assert job.records == (job.done, job.done.parent / "subgoals.jsonl")  # subgoal mode's log
    job.done.parent.mkdir(parents=True)
    job.done.write_text(json.dumps({"episodes": 8, "trials": 1, "missing": 0}))  # 8 subgoals of one trial
    assert not job.finished()
    job.done.write_text(json.dumps({"episodes": 7, "trials": 2, "missing": 1}))
    assert not job.finished()
    job.done.write_text(json.dumps({"episodes": 8, "trials": 2, "missing": 0}))
    assert job.finished()


def test_write_doc_replaces_only_the_tables(results, tmp_path):
    doc = tmp_path / "results.md"
    results.write_doc(doc, "table one\n")
    doc.write_text("# Title\n\nintro\n\n" + doc.read_text() + "\n\n## Discussion\n\nkept\n")
    results.write_doc(doc, "table two\n")
    text = doc.read_text()
    assert "table two" in text and "table one" not in text
    assert text.startswith("# Title\n\nintro") and text.endswith("## Discussion\n\nkept\n")


def test_the_defaults_evaluate_at_least_100_episodes_per_split(results):
    args = results.parser().parse_args([])
    assert (args.episodes, args.valid, args.train) == (100, 100, 1500)


def test_sr_cells_show_the_wilson_interval_also_for_old_summaries(results):
    # 12 of 100: Wilson 95 % (0.069993, 0.198123)
    new = {"episodes": 100, "success_rate": 0.12, "success_rate_ci": [0.069993, 0.198123]}
    old = {"episodes": 100, "success_rate": 0.12}  # written before summaries had the interval
    assert results.sr_cell(new) == results.sr_cell(old) == "12.0 [7.0, 19.8]"
    assert results.sr_cell({"episodes": 30, "success_rate": 0.0}) == "0.0 [0.0, 11.4]"
    assert results.sr_cell({}) == "–" and results.sr_cell({"episodes": 0}) == "–"


def _fake_runs(results, out: Path) -> None:
    """A summary of MOCA on valid_seen, an old-style one on valid_unseen, and training logs of two runs."""
    moca = next(r for r in results.ROWS if r.label == "MOCA")
    seen, unseen = results.eval_dir(out, moca, "valid_seen"), results.eval_dir(out, moca, "valid_unseen")
    for folder, summary in ((seen, {"episodes": 100, "success_rate": 0.5, "success_rate_ci": [0.40383, 0.59617]}),
                            (unseen, {"episodes": 100, "success_rate": 0.1})):
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps({**summary, "plw_success_rate": 0.25,
                                                         "goal_condition_rate": 0.6, "plw_goal_condition_rate": 0.3}))
    for run, columns in ((out / "runs" / "moca", "step,loss,valid_action_accuracy"),
                         (out / "runs" / "seq2seq", "step,loss,valid_action_accuracy"),
                         (out / "maskgen", "step,loss,class_loss")):
        run.mkdir(parents=True)
        rows = [f"{s},{4.0 / s:.4f},{s / 20 if s % 5 == 0 else ''}" for s in range(1, 21)]
        (run / "log.csv").write_text("\n".join([columns, *rows]) + "\n")


def test_the_table_has_intervals_and_the_training_curves(results, tmp_path):
    out, docs = tmp_path / "out", tmp_path / "docs"
    _fake_runs(results, out)
    docs.mkdir()
    text = results.table(_args(out), results.plan(_args(out)), docs)
    moca_row = next(line for line in text.splitlines() if line.startswith("| MOCA |"))
    assert moca_row.startswith("| MOCA | 50.0 [40.4, 59.6] | 25.0 | 60.0 | 30.0 | 10.0 [5.5, 17.4] | 25.0 |")
    assert "| Random (floor) | – | – |" in text  # not run yet
    assert "![Training curves of the policies](results_curves.png)" in text
    assert "![Training loss of the mask generator](results_maskgen_curve.png)" in text
    for name in ("results_curves.png", "results_maskgen_curve.png"):
        assert (docs / name).stat().st_size > 10_000
    assert "results_curves.png" not in results.table(_args(out), results.plan(_args(out)))  # no pictures asked


def test_dry_run_and_table_only(results, tmp_path, capsys):
    out, doc = tmp_path / "out", tmp_path / "docs" / "results.md"
    assert results.main(["--dry-run", "--out", str(out), "--doc", str(doc)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed and all(line.startswith("to do ") for line in printed)
    assert any("--max-episodes 100" in line for line in printed) and any("--train 1500" in line for line in printed)
    assert not doc.exists() and not out.exists()
    _fake_runs(results, out)
    doc.parent.mkdir()
    assert results.main(["--table-only", "--out", str(out), "--doc", str(doc), "--records", ""]) == 0
    assert "50.0 [40.4, 59.6]" in doc.read_text() and (doc.parent / "results_curves.png").exists()


def test_the_mask_generator_is_broken_down_by_size_and_class(results):
    row = {"recall50": 0.5, "precision50": 0.25, "n_instances": 40, "n_detections": 80}
    metrics = {"valid_seen": {"by_size": {"small (<100 px)": row, "medium (100-1000 px)": row,
                                          "large (>=1000 px)": row},
                              "by_class": {"Apple": row, "Fridge": row | {"n_instances": 3}}}}
    lines = results.maskgen_breakdown(metrics)
    assert "| valid_seen | 0.50 / 0.25 (40) | 0.50 / 0.25 (40) | 0.50 / 0.25 (40) |" in lines
    assert "| Apple | 0.50 / 0.25 (40) |" in lines
    assert not any(line.startswith("| Fridge") for line in lines)  # too few instances to say anything
    assert results.maskgen_breakdown({"valid_seen": {"semantic_miou": 0.1}}) == []  # an older metrics.json


def test_only_steps_missing_from_the_records_run_and_what_they_need(results, tmp_path):
    jobs = results.plan(_args(tmp_path))
    by_name = {j.name: j for j in jobs}
    assert {j.name for j in results.to_run(jobs)} == set(by_name)  # nothing done: everything runs
    for job in jobs:  # the records of every step restored, no product on this machine
        if job.records:
            job.done.parent.mkdir(parents=True, exist_ok=True)
            job.done.write_text(json.dumps({"episodes": 3, "trials": 3, "missing": 0}))
    assert results.to_run(jobs) == []  # the table can be written, nothing needs running
    moca_seen = by_name["eval:moca:valid_seen"]
    moca_seen.done.unlink()  # one evaluation is not recorded: it runs, with what it waits for
    assert [j.name for j in results.to_run(jobs)] == ["generate", "render", "perception", "maskgen", "features",
                                                      "train:moca", "eval:moca:valid_seen"]
    by_name["train:moca"].product.write_bytes(b"a checkpoint")  # a checkpoint at hand: no training, no dataset
    (tmp_path / "data").mkdir()
    by_name["generate"].product.write_text("")
    assert [j.name for j in results.to_run(jobs)] == ["eval:moca:valid_seen"]


def test_reference_checkpoints_stand_in_for_the_trainings_that_made_them(results, tmp_path):
    jobs = results.plan(_args(tmp_path / "out"))
    train = next(j for j in jobs if j.name == "train:moca")
    reference = tmp_path / "reference"
    reference.mkdir()
    (reference / "moca.pt").write_bytes(b"weights")
    (reference / "seq2seq.pt").write_bytes(b"other weights")
    manifest = {"moca.pt": {"kind": "moca", "command": results.displayed(train)},
                "seq2seq.pt": {"kind": "seq2seq", "command": "moca-sim train seq2seq --data elsewhere"}}
    manifest["moca.pt"]["sha256"] = hashlib.sha256(b"weights").hexdigest()
    (reference / "manifest.json").write_text(json.dumps(manifest))
    assert results.install_references(jobs, reference) == ["train:moca"]  # another command's: not installed
    assert train.product.read_bytes() == b"weights"
    assert results.install_references(jobs, reference) == ["train:moca"]  # still the reference
    train.product.write_bytes(b"trained further")
    assert results.install_references(jobs, reference) == []  # a checkpoint of its own is kept, and not final


def test_the_repository_references_match_the_default_commands(results):
    jobs = results.plan(results.parser().parse_args([]))
    manifest = json.loads((ROOT / "agents" / "reference" / "manifest.json").read_text())
    commands = {results.displayed(j) for j in jobs}
    assert all(entry["command"] in commands for entry in manifest.values())
