"""The asking-agent results table (issue 16): SCoA, its gates' baselines (never, random at SCoA's rate, always,
model confusion), its ablations without L_WeTA and L_WaTA, SCoA's imitation phase alone (its training stopped where
RL begins, with its own never and random gates), SCoA's checkpoint with MOCA's obstruction detection at test (with
the never and random gates), and #10's Seq2Seq and vision-only agents, on valid_seen
and valid_unseen houses of MocaSim/VDN-v0; written to ``table.md`` and to its own section of ``docs/results.md``.

Each trained row is one ``moca-sim train`` command (listed in the table); the two rows of #10 are
``tools/results_nav.py``'s own runs (``--nav-out``, its records ``--nav-records``: trained here only if that tool
has not trained them yet, by its commands into its folders); the gate baselines are SCoA's own checkpoint run with
another gate (the random gate at the asking rate SCoA measured on the same split and in the same setting). Every
SCoA row is evaluated oracle-free, with self-answers, as the paper evaluates SCoA, except the rows marked "oracle at
test" (the random, always, model-confusion and SCoA gates with the oracle answering, where asking brings information
the agent lacks). Every row's actions are greedy (SCoA's learned gate samples eq. 1 from a per-episode seed) on the
first ``--episodes`` episodes of seed ``--seed`` of each split (the same episodes for every row: the environment's
episodes are pure functions of (seed, k)) in houses of ``--rooms`` rooms. Everything resumes, on this machine and
the next: two trainings run at a time (``--jobs``), a training command is skipped once its ``metrics.json`` exists,
an evaluation appends each episode's metrics to ``eval/<row>/<split>.jsonl`` and continues after the last one
written, and the run's records (``--records``, default ``results/scoa``, kept in git: ``tools/run_records.py``) get
each training's folder as the trainer writes it and every evaluated episode; a fresh ``--out`` is filled from them
first. Below the table, SCoA's goal progress minus each gate's, paired episode by episode, with the 95 % interval of
the mean difference, and the issue's criterion (SCoA against never and random asking on valid_unseen) re-read on
``--criterion-episodes`` episodes of those three rows. The first episode of each SCoA row and split is also
written as a trace (``eval/<row>/<split>_trace0.json``) for ``moca-sim viz --nav-trace``.

    python tools/results_scoa.py --detector runs/maskgen/checkpoint.pt      # cpu configs, into out/results_scoa
    python tools/results_scoa.py --config tiny --episodes 2 --criterion-episodes 0 --rooms 2 \\
        --out out/results_scoa_tiny --records '' --nav-out out/results_nav_tiny --nav-records '' --no-docs
    python tools/results_scoa.py --dry-run                                   # the commands only
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import json
import os
import shlex
import sys
from dataclasses import dataclass, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_sections  # noqa: E402
import results_nav  # noqa: E402
from run_records import Training, add_arguments, open_records, positive, run_trainings, save  # noqa: E402

SPLITS = ("valid_seen", "valid_unseen")
COLUMNS = (("goal_progress", "GP (m)", 2), ("success", "SR", 2), ("oracle_success", "OSR", 2), ("spl", "SPL", 2),
           ("questions_per_episode", "Q/ep", 1), ("asking_rate", "ask rate", 2), ("closer_share", "closer", 2))
BEGIN, END = "<!-- results_scoa.py: begin -->", "<!-- results_scoa.py: end -->"


@dataclass(frozen=True)
class Row:
    """A line of the table: label, evaluation folder ``key``, run folder, ``moca-sim train`` arguments, and for
    SCoA checkpoints the gate, the answers, whether the oracle is there at test, whether the greedy actions pass
    through MOCA's obstruction detection (``obstruction``) and, for a random gate, the key of the learned-gate row
    whose measured asking rate it asks at (``rate_from``)."""

    label: str
    key: str
    run: str
    train: tuple[str, ...]
    gate: str | None = None
    answers: str = "self"
    oracle: bool = False
    obstruction: bool = False
    rate_from: str | None = None


SCOA = ("scoa",)
SCOA_IL = ("scoa", "--imitation-only")
ROWS: tuple[Row, ...] = (
    Row("Seq2Seq student forcing, vision only (#10)", "il_student_vision", "il_student_vision",
        ("nav-il", "--forcing", "student", "--modality", "vision")),
    Row("Seq2Seq student forcing (#10)", "il_student", "il_student", ("nav-il", "--forcing", "student")),
    Row("Never ask", "never", "scoa", SCOA, gate="never"),
    Row("Random ask (at SCoA's rate)", "random", "scoa", SCOA, gate="random", rate_from="scoa"),
    Row("Always ask", "always", "scoa", SCOA, gate="always"),
    Row("Model confusion (top two within 0.1)", "confusion", "scoa", SCOA, gate="confusion"),
    Row("SCoA without L_WeTA", "no_weta", "scoa_no_weta", ("scoa", "--no-weta-loss"), gate="learned"),
    Row("SCoA without L_WaTA", "no_wata", "scoa_no_wata", ("scoa", "--no-wata-loss"), gate="learned"),
    Row("SCoA (self-Q&A, no oracle)", "scoa", "scoa", SCOA, gate="learned"),
    Row("Random ask, oracle at test (at SCoA's rate with it)", "random_oracle", "scoa", SCOA, gate="random",
        answers="oracle", oracle=True, rate_from="scoa_oracle"),
    Row("Always ask, oracle at test", "always_oracle", "scoa", SCOA, gate="always", answers="oracle", oracle=True),
    Row("Model confusion, oracle at test", "confusion_oracle", "scoa", SCOA, gate="confusion", answers="oracle",
        oracle=True),
    Row("SCoA, oracle at test", "scoa_oracle", "scoa", SCOA, gate="learned", answers="oracle", oracle=True),
    Row("Never ask + obstruction detection at test", "never_obstruction", "scoa", SCOA, gate="never",
        obstruction=True),
    Row("Random ask + obstruction detection at test (at its rate)", "random_obstruction", "scoa", SCOA,
        gate="random", obstruction=True, rate_from="scoa_obstruction"),
    Row("SCoA + obstruction detection at test (self-Q&A, no oracle)", "scoa_obstruction", "scoa", SCOA,
        gate="learned", obstruction=True),
    Row("SCoA imitation only: never ask", "il_never", "scoa_il", SCOA_IL, gate="never"),
    Row("SCoA imitation only: random ask (at its rate)", "il_random", "scoa_il", SCOA_IL, gate="random",
        rate_from="il_scoa"),
    Row("SCoA imitation only (self-Q&A, no oracle)", "il_scoa", "scoa_il", SCOA_IL, gate="learned"),
    Row("SCoA imitation only: random ask, oracle at test (at its rate with it)", "il_random_oracle", "scoa_il",
        SCOA_IL, gate="random", answers="oracle", oracle=True, rate_from="il_scoa_oracle"),
    Row("SCoA imitation only, oracle at test", "il_scoa_oracle", "scoa_il", SCOA_IL, gate="learned",
        answers="oracle", oracle=True),
)


#: The rows by evaluation key.
BY_KEY = {row.key: row for row in ROWS}


def _cli(*args: str) -> list[str]:
    return [str(Path(sys.executable).with_name("moca-sim")), *args]


def run_dir(row: Row, out: Path, nav_out: Path) -> Path:
    """The row's run folder: #10's rows (no gate) are ``tools/results_nav.py``'s runs in ``nav_out``."""
    return (nav_out if row.gate is None else out) / "runs" / row.run


def train_command(row: Row, out: Path, config: str, detector: str | None, nav_out: Path) -> list[str]:
    if row.gate is None:
        return results_nav.train_command(next(r for r in results_nav.ROWS if r.run == row.run), nav_out, config)
    extra = ["--detector", detector] if detector and row.train[0] == "scoa" else []
    return _cli("train", row.train[0], "--config", config, "--out", str(run_dir(row, out, nav_out)), *row.train[1:],
                *extra, "--quiet")


def trained_rows() -> list[Row]:
    """One row per run folder (the first that trains it), in training order."""
    seen, out = set(), []
    for row in ROWS:
        if row.run not in seen:
            seen.add(row.run)
            out.append(row)
    return out


def _houses(env_config, split: str, rooms: int | None):
    """The row's environment on ``split``: houses of ``rooms`` rooms (None: as it was trained)."""
    env_config = env_config.with_split(split)
    return env_config if rooms is None else replace(env_config, rooms=rooms, room_types=None)


def _run_nav(run: Path, split: str, rooms, episodes: int, seed: int, scores: list, record) -> None:
    from agents import runs
    from agents.nav.agent import agent_for
    from agents.nav.config import from_dict
    from agents.nav.env import EnvConfig

    path = run / runs.CHECKPOINT
    ckpt = runs.read_checkpoint(path, ("nav-il", "nav-a2c", "nav-trpo"))
    env = _houses(from_dict(EnvConfig, ckpt["config"]["env"]), split, rooms).make()
    policy = agent_for(path)
    try:
        for k in range(len(scores), episodes):
            observation, info = env.reset(seed=seed, options={"episode_index": k})
            policy.reset(info)
            done = False
            while not done:
                observation, _, terminated, truncated, info = env.step(policy(observation, info))
                done = terminated or truncated
            metrics = info["metrics"] | {"decisions": info["steps"]}
            metrics["asking_rate"] = metrics["questions"] / metrics["decisions"]
            record(metrics)
    finally:
        env.close()


def scoa_checkpoint(run: Path) -> Path:
    """The checkpoint a SCoA row is evaluated from: the run's ``best.pt`` (its best oracle-free valid_seen goal
    progress; the training can degrade it in its RL phase), else its last."""
    from agents import runs
    from agents.scoa.train import BEST

    return run / BEST if (run / BEST).exists() else run / runs.CHECKPOINT


def _run_scoa(row: Row, out: Path, split: str, rooms, episodes: int, seed: int, scores: list, record,
              rate: float | None) -> None:
    from agents.scoa.agent import evaluate_episode, load_scoa, trained_env, write_trace
    from agents.scoa.baselines import Gate
    from agents.scoa.episode import EpisodeMode

    policy, views, ckpt = load_scoa(scoa_checkpoint(out / "runs" / row.run))
    gate = Gate(row.gate, rate=0.0 if rate is None else rate, seed=seed)
    mode = EpisodeMode(gate=gate, answers=row.answers, oracle=row.oracle, obstruction=row.obstruction)
    env = _houses(trained_env(ckpt), split, rooms).make()
    try:
        for k in range(len(scores), episodes):
            result = evaluate_episode(env, policy, views, seed, k, mode)
            if k == 0:
                write_trace(env, result, out / "eval" / row.key / f"{split}_trace0.json")
            record(result.metrics)
    finally:
        env.close()


def evaluate_row(row: Row, out: Path, split: str, rooms: int | None, episodes: int, seed: int,
                 rate: float | None = None, nav_out: Path | None = None, records: Path | None = None) -> dict:
    """The row's summary on ``split``, evaluating only the episodes its ``.jsonl`` does not hold yet (each one
    written, and copied into ``records``, as it ends); ``rate`` is the random gate's asking rate, ``nav_out``
    where #10's runs are (None: ``out``)."""
    import torch

    from agents.scoa.agent import summarize

    torch.set_num_threads(1)
    path = out / "eval" / row.key / f"{split}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    scores = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    if len(scores) < episodes:
        with path.open("a") as f:
            def record(metrics: dict) -> None:
                scores.append(metrics)
                f.write(json.dumps(metrics) + "\n")
                f.flush()
                if records is not None:
                    save(out, records, (path,))

            if row.gate is None:
                _run_nav(run_dir(row, out, nav_out or out), split, rooms, episodes, seed, scores, record)
            else:
                _run_scoa(row, out, split, rooms, episodes, seed, scores, record, rate)
    return summarize(scores[:episodes])


def _cell(value, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def table(results: dict, out: Path, config: str, detector: str | None, nav_out: Path) -> str:
    """The markdown table of ``results`` (label → split → summary)."""
    head = ["model"] + [f"{name} {s.split('_')[1]}" for _, name, _ in COLUMNS for s in SPLITS] + ["training",
                                                                                                   "command"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 3) + "---:|---|"]
    for row in ROWS:
        cells = [row.label] + [_cell(results[row.label][s][key], digits) for key, _, digits in COLUMNS
                               for s in SPLITS]
        metrics_path = run_dir(row, out, nav_out) / "metrics.json"
        metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
        cell = f"{metrics['train_seconds'] / 60:.1f} min" if metrics else "–"
        if metrics.get("best_step") is not None:
            cell += f", best.pt: update {metrics['best_step']} of {metrics['updates']}"
        cells.append(cell)
        command = shlex.join(["moca-sim", *train_command(row, out, config, detector, nav_out)[1:]])
        if row.gate not in (None, "learned"):
            command += f"  (evaluated with the {row.gate} gate)"
        if row.oracle:
            command += "  (evaluated with the oracle's answers)"
        cells.append(f"`{command}`")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: SCoA's rows against the gates evaluated on the same checkpoint and episodes: (SCoA row key, the others' keys).
PAIRED = (("scoa", ("never", "random", "always", "confusion")),
          ("scoa_oracle", ("never", "random_oracle", "always_oracle", "confusion_oracle")),
          ("scoa_obstruction", ("never_obstruction", "random_obstruction")),
          ("il_scoa", ("il_never", "il_random")), ("il_scoa_oracle", ("il_never", "il_random_oracle")))


def paired_table(out: Path, episodes: int) -> str:
    """SCoA's goal progress minus each gate's, episode by episode (the same episodes, the same checkpoint), with
    the 95 % interval of the mean difference (:func:`moca_sim.eval.metrics.paired_difference`)."""
    from moca_sim.eval.metrics import paired_difference

    lines = ["| SCoA's GP minus the row's (m, mean [95 % interval]) | " + " | ".join(SPLITS) + " |",
             "|---|" + "---:|" * len(SPLITS)]
    for key, others in PAIRED:
        for other in others:
            cells = []
            for split in SPLITS:
                cells.append(results_nav.interval(paired_difference(
                    results_nav.episode_values(out, key, split, episodes),
                    results_nav.episode_values(out, other, split, episodes))))
            lines.append(f"| {BY_KEY[key].label} − {BY_KEY[other].label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The issue's criterion: SCoA against never and random asking on valid_unseen (oracle-free), re-read on more
#: episodes than the table (``--criterion-episodes``) where 50 do not resolve the differences sought.
CRITERION = ("scoa", ("never", "random"))
CRITERION_SPLIT = "valid_unseen"


def criterion_text(out: Path, episodes: int) -> str:
    """SCoA's, never-asking's and random-asking's goal progress and questions on the first ``episodes`` valid_unseen
    episodes, and SCoA's paired differences with the two (their ``.jsonl`` files must hold that many)."""
    from moca_sim.eval.metrics import paired_difference

    key, others = CRITERION
    values = {k: results_nav.episode_values(out, k, CRITERION_SPLIT, episodes) for k in (key, *others)}
    questions = {k: sum(results_nav.episode_values(out, k, CRITERION_SPLIT, episodes, "questions")) / episodes
                 for k in (key, *others)}
    rows = "; ".join(f"{BY_KEY[k].label} {sum(v) / episodes:.2f} m at {questions[k]:.1f} questions per episode"
                     for k, v in values.items())
    pairs = "; ".join(f"{BY_KEY[key].label} − {BY_KEY[k].label}: "
                      + results_nav.interval(paired_difference(values[key], values[k])) for k in others)
    return (f"The criterion on the first {episodes} {CRITERION_SPLIT} episodes (the random gate at the table's "
            f"rate): goal progress {rows}. Paired (m, mean [95 % interval]): {pairs}.")


def random_rate(results: dict, row: Row, split: str) -> float | None:
    """The asking rate a random-gate row asks at on ``split``: its ``rate_from`` row's measured one in ``results``
    (None for any other gate)."""
    return results[BY_KEY[row.rate_from].label][split]["asking_rate"] if row.gate == "random" else None


def write_docs(docs: Path, text: str) -> None:
    """Put ``text`` between this tool's markers in ``docs`` (appended as a new section the first time)."""
    doc_sections.write_section(docs, text, BEGIN, END, "## The asking agent: SCoA and its baselines (issue 16)")


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--out", default="out/results_scoa",
                   help="runs, evaluations and table.md (default out/results_scoa)")
    p.add_argument("--config", choices=["cpu", "paper", "tiny"], default="cpu", help="every trainer's --config")
    p.add_argument("--detector", default=None,
                   help="the mask generator checkpoint SCoA detects with (default: the config's: 'reference', the "
                   "committed one, for cpu and paper; an untrained seeded one for tiny)")
    p.add_argument("--episodes", type=positive, default=50, help="episodes per split (default 50)")
    p.add_argument("--rooms", type=int, default=4, help="rooms of the evaluation houses (default 4)")
    p.add_argument("--seed", type=int, default=0, help="the evaluation episodes' seed (default 0)")
    p.add_argument("--criterion-episodes", type=int, default=400,
                   help="valid_unseen episodes of the SCoA, never and random rows for the issue's criterion, beneath "
                   "the table (default 400: a 0.1 m difference needs about that many; 0, or any number up to "
                   "--episodes, evaluates none beyond the table's)")
    p.add_argument("--nav-out", default="out/results_nav",
                   help="tools/results_nav.py's --out, whose Seq2Seq runs are #10's rows (default out/results_nav)")
    p.add_argument("--nav-records", default="results/nav",
                   help="tools/results_nav.py's --records (default results/nav; '' for none)")
    add_arguments(p, "results/scoa")
    p.add_argument("--docs", default="docs/results.md", help="the results page whose section this writes")
    p.add_argument("--no-docs", action="store_true", help="write table.md only, not the docs section")
    p.add_argument("--dry-run", action="store_true", help="print the training commands and stop")
    args = p.parse_args(argv)
    out, nav_out = Path(args.out), Path(args.nav_out)
    if args.dry_run:
        for row in trained_rows():
            print(shlex.join(train_command(row, out, args.config, args.detector, nav_out)))
        return ""
    settings = {"config": args.config, "seed": args.seed}
    nav_records = open_records(nav_out, args.nav_records, settings)
    records = open_records(out, args.records, settings | {"rooms": args.rooms, "detector": args.detector})
    env = os.environ | {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    for nav, folder, kept in ((True, nav_out, nav_records), (False, out, records)):  # #10's runs, then SCoA's
        rows = [row for row in trained_rows() if (row.gate is None) == nav]
        run_trainings([Training(run_dir(row, out, nav_out), tuple(train_command(row, out, args.config, args.detector,
                                                                                 nav_out))) for row in rows],
                      folder, kept, jobs=args.jobs, env=env)
    results: dict = {}
    order = sorted(ROWS, key=lambda r: r.gate == "random")  # the random gates need SCoA's measured rates
    for row in order:
        results[row.label] = {}
        for split in SPLITS:
            results[row.label][split] = evaluate_row(row, out, split, args.rooms, args.episodes, args.seed,
                                                     random_rate(results, row, split), nav_out, records)
        print(row.label, {s: round(results[row.label][s]["goal_progress"], 3) for s in SPLITS}, flush=True)
    criterion = max(args.criterion_episodes, args.episodes)
    for key in (CRITERION[0], *CRITERION[1]):
        evaluate_row(BY_KEY[key], out, CRITERION_SPLIT, args.rooms, criterion, args.seed,
                     random_rate(results, BY_KEY[key], CRITERION_SPLIT), nav_out, records)
    rates = "; ".join(f"{BY_KEY[r.rate_from].label}: " + ", ".join(
        f"{s} {results[BY_KEY[r.rate_from].label][s]['asking_rate']:.2f}" for s in SPLITS) for r in ROWS if r.rate_from)
    legend = (f"{args.episodes} episodes per split (seed {args.seed}) in {args.rooms}-room houses, trainers' --config "
              f"{args.config}. GP: goal progress (m), SR/OSR: (oracle) success rate, SPL; Q/ep: questions per "
              "episode; ask rate: questions per decision; closer: the share of questions after which the agent "
              "was closer to the goal by the next question (or the end) than when it asked (SCoA's Fig. 4). SCoA "
              "rows run oracle-free with self-answers unless marked, from each run's best.pt (the update of its best "
              "oracle-free validation goal progress on valid_seen, in the training column); each random gate asks at "
              f"its learned gate's rate in the same setting ({rates}). The imitation-only rows are SCoA's training "
              "stopped where its RL phase begins. The obstruction-detection rows pass each greedy action through "
              "MOCA's rule (a MoveAhead repeated on an unchanged view becomes the likelier rotation): the policy does "
              "not see that a move was blocked. The rows marked \"oracle at test\" let the oracle answer "
              "every question: there the gates differ in when they ask for information the agent lacks.")
    text = (legend + "\n\n" + table(results, out, args.config, args.detector, nav_out) + "\n\n"
            + "SCoA against the gates on the same episodes and checkpoint (a positive interval: SCoA goes further):"
            + "\n\n" + paired_table(out, args.episodes) + "\n\n" + criterion_text(out, criterion))
    (out / "table.md").write_text(text + "\n")
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    if not args.no_docs:
        write_docs(Path(args.docs), text)
    print(text)
    return text


if __name__ == "__main__":
    main()
