"""tools/results.py: it plans every row the results table needs, skips finished steps, and keeps the
hand-written text of the document around the tables it writes."""

import argparse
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
    return argparse.Namespace(out=str(out), train=4, valid=2, size=64, episodes=3, subgoal_trials=2, jobs=2)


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
    assert agents == {"random", "expert", "seq2seq", "moca", "moca-random-instance", "moca-no-obstruction"}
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


def test_write_doc_replaces_only_the_tables(results, tmp_path):
    doc = tmp_path / "results.md"
    results.write_doc(doc, "table one\n")
    doc.write_text("# Title\n\nintro\n\n" + doc.read_text() + "\n\n## Discussion\n\nkept\n")
    results.write_doc(doc, "table two\n")
    text = doc.read_text()
    assert "table two" in text and "table one" not in text
    assert text.startswith("# Title\n\nintro") and text.endswith("## Discussion\n\nkept\n")
