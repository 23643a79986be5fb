"""The navigation results table: baselines, Seq2Seq imitation and its unimodal ablations, A2C, TRPO and IL+A2C on
MocaSim/VDN-v0, on valid_seen and valid_unseen; into ``table.md`` and its own section of ``docs/results.md``.

Each row is trained by one ``moca-sim train`` command (listed in the table), two at a time (``--jobs``), each
evaluated greedily on the first ``--episodes`` episodes of seed ``--seed`` of each split through
``moca_sim.envs.vdn``'s harness (the episodes of a seed are pure functions of (seed, k), the same for every row).
Columns: goal progress (m), SR, OSR, SPL, NE (m), training time and the command. Beside the doc,
``results_nav_curves.png`` draws the trainings' curves: imitation loss and validation success, RL return, goal
progress and entropy.

Everything resumes, on this machine and the next: a training continues from its checkpoint and is skipped once
its ``metrics.json`` exists; an evaluation appends each episode's metrics to ``eval/<row>/<split>.jsonl`` and
continues after the last one written. The run's records (``--records``, default ``results/nav``, kept in git:
``tools/run_records.py``) hold each training's folder as far as it got (its small checkpoint, logs and metrics,
copied as the trainer writes them) and every evaluation's episodes; a fresh ``--out`` is filled from them first.

    python tools/results_nav.py                         # --config cpu, 100 episodes per split, into out/results_nav
    python tools/results_nav.py --config tiny --episodes 2 --out out/results_nav_tiny --records '' --no-docs
    python tools/results_nav.py --dry-run               # the commands only
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import json
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_sections  # noqa: E402
from run_records import Training, add_arguments, open_records, positive, run_trainings, save  # noqa: E402

SPLITS = ("valid_seen", "valid_unseen")
COLUMNS = (("goal_progress", "GP (m)"), ("success", "SR"), ("oracle_success", "OSR"), ("spl", "SPL"),
           ("navigation_error", "NE (m)"))
BEGIN, END = "<!-- results_nav.py: begin -->", "<!-- results_nav.py: end -->"
CURVES = "results_nav_curves.png"


@dataclass(frozen=True)
class Row:
    """A line of the table: its label, its run folder (None: a baseline), its ``moca-sim train`` arguments, the
    run folders whose training it starts from, and whether its greedy actions pass through obstruction detection
    at test (``obstruction``; :class:`agents.nav.agent.GreedyAction`)."""

    label: str
    run: str | None
    train: tuple[str, ...] = ()
    after: tuple[str, ...] = ()
    obstruction: bool = False

    @property
    def key(self) -> str:
        """The row's evaluation folder under ``eval/``: its run's (or baseline's) name, ``_obstruction`` added
        where it is evaluated with obstruction detection."""
        return (self.run or self.train[0]) + ("_obstruction" if self.obstruction else "")


ROWS = (
    Row("Shortest path (ceiling)", None, ("shortest_path",)),
    Row("Random (floor)", None, ("random",)),
    Row("Seq2Seq teacher forcing, vision only", "il_vision",
        ("nav-il", "--forcing", "teacher", "--modality", "vision")),
    Row("Seq2Seq teacher forcing, instruction/dialog only", "il_language",
        ("nav-il", "--forcing", "teacher", "--modality", "language")),
    Row("Seq2Seq teacher forcing", "il", ("nav-il", "--forcing", "teacher")),
    Row("Seq2Seq student forcing, vision only", "il_student_vision",
        ("nav-il", "--forcing", "student", "--modality", "vision")),
    Row("Seq2Seq student forcing, instruction/dialog only", "il_student_language",
        ("nav-il", "--forcing", "student", "--modality", "language")),
    Row("Seq2Seq student forcing", "il_student", ("nav-il", "--forcing", "student")),
    Row("A2C", "a2c", ("a2c",)),
    Row("TRPO", "trpo", ("trpo",)),
    Row("IL + A2C (Seq2Seq student forcing, then A2C)", "il_a2c", ("a2c", "--init", "{runs}/il_student/checkpoint.pt"),
        ("il_student",)),
)


def _cli(*args: str) -> list[str]:
    return [str(Path(sys.executable).with_name("moca-sim")), *args]


def train_command(row: Row, out: Path, config: str) -> list[str]:
    runs = out / "runs"
    extra = [a.replace("{runs}", str(runs)) for a in row.train[1:]]
    return _cli("train", row.train[0], "--config", config, "--out", str(runs / row.run), *extra, "--quiet")


def trainings(out: Path, config: str) -> list[Training]:
    """Every trained row's training, in the table's order."""
    runs = out / "runs"
    return [Training(runs / row.run, tuple(train_command(row, out, config)), tuple(runs / a for a in row.after))
            for row in ROWS if row.run]


def _env_config(row: Row, out: Path, config: str):
    """The environment the row was trained on (its checkpoint's), or the config's for a baseline."""
    from agents import runs
    from agents.nav.config import from_dict
    from agents.nav.env import EnvConfig
    from agents.nav.il import CONFIGS

    if row.run is None:
        return CONFIGS[config].env
    ckpt = runs.read_checkpoint(out / "runs" / row.run / runs.CHECKPOINT, ("nav-il", "nav-a2c", "nav-trpo"))
    return from_dict(EnvConfig, ckpt["config"]["env"])


def _policy(row: Row, out: Path, env):
    from agents import runs
    from agents.nav.agent import agent_for
    from moca_sim.envs.vdn import RandomPolicy, ShortestPathPolicy
    from moca_sim.errors import InvalidValueError

    if row.run is None:
        if row.obstruction:
            raise InvalidValueError(f"{row.label}: obstruction detection needs a trained policy's logits, not a "
                                    "baseline's")
        return ShortestPathPolicy(env) if row.train[0] == "shortest_path" else RandomPolicy(env, seed=0)
    return agent_for(out / "runs" / row.run / runs.CHECKPOINT, obstruction=row.obstruction)


def interval(values: tuple[float, float, float]) -> str:
    """A ``(mean, low, high)`` difference as the results pages print it: ``+0.12 [-0.05, +0.29]``."""
    return "{:+.2f} [{:+.2f}, {:+.2f}]".format(*values)


def episode_values(out: Path, key: str, split: str, episodes: int, metric: str = "goal_progress") -> list[float]:
    """``metric`` of the first ``episodes`` episodes of ``split`` in the evaluation folder ``out/eval/<key>`` (the
    ``.jsonl`` each tool's ``evaluate_row`` writes)."""
    lines = (out / "eval" / key / f"{split}.jsonl").read_text().splitlines()[:episodes]
    return [float(json.loads(line)[metric]) for line in lines]


def evaluate_row(row: Row, out: Path, config: str, split: str, episodes: int, seed: int,
                 records: Path | None = None) -> dict:
    """The row's summary on ``split``, evaluating only the episodes its ``.jsonl`` does not hold yet (each one
    written, and copied into ``records``, as it ends)."""
    import torch

    from moca_sim.eval.metrics import summarize_navigation_episodes

    torch.set_num_threads(1)
    path = out / "eval" / row.key / f"{split}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    scores = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    if len(scores) < episodes:
        env = _env_config(row, out, config).with_split(split).make()
        policy = _policy(row, out, env)
        try:
            with path.open("a") as f:
                for k in range(len(scores), episodes):  # as moca_sim.envs.vdn.evaluate, one episode at a time
                    observation, info = env.reset(seed=seed, options={"episode_index": k})
                    if hasattr(policy, "reset"):
                        policy.reset(info)
                    done = False
                    while not done:
                        observation, _, terminated, truncated, info = env.step(policy(observation, info))
                        done = terminated or truncated
                    scores.append(info["metrics"])
                    f.write(json.dumps(info["metrics"]) + "\n")
                    f.flush()
                    if records is not None:
                        save(out, records, (path,))
        finally:
            env.close()
    return summarize_navigation_episodes(scores[:episodes])


def table(results: dict, out: Path, config: str) -> str:
    head = ["model"] + [f"{name} {s.split('_')[1]}" for _, name in COLUMNS for s in SPLITS] + ["training", "command"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 2) + "---|"]
    for row in ROWS:
        cells = [row.label]
        for key, _ in COLUMNS:
            for split in SPLITS:
                cells.append(f"{results[row.label][split][key]:.2f}")
        if row.run:
            metrics = json.loads((out / "runs" / row.run / "metrics.json").read_text())
            cells.append(f"{metrics['train_seconds'] / 60:.1f} min")
            command = ["moca-sim", *train_command(row, out, config)[1:]]
            cells.append("`" + shlex.join(command) + "`")
        else:
            cells += ["–", "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def curves(out: Path, picture: Path) -> Path | None:
    """Draw the trainings' curves into ``picture`` (None, drawing nothing, before any run has logged)."""
    from agents.curves import plot_log_columns

    logged = [row for row in ROWS if row.run and (out / "runs" / row.run / "log.csv").is_file()]
    if not logged:
        return None
    il = {row.label: out / "runs" / row.run for row in logged if row.train[0] == "nav-il"}
    rl = {row.label: out / "runs" / row.run for row in logged if row.train[0] != "nav-il"}
    panels = {"loss": "imitation loss", "valid_success": "validation SR (imitation)"} if il else {}
    panels |= {"return": "RL episode return", "goal_progress": "RL goal progress (m)",
               "entropy_loss": "RL entropy loss (minus the entropy)"} if rl else {}
    return plot_log_columns(il | rl, panels, picture, title="navigation training (valid_seen validation)")


def write_docs(docs: Path, text: str) -> None:
    """Put ``text`` between this tool's markers in ``docs`` (appended as a new section the first time)."""
    doc_sections.write_section(docs, text, BEGIN, END, "## Navigation agents: Seq2Seq, A2C and TRPO (issue 15)")


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--out", default="out/results_nav", help="runs, evaluations and table.md (default out/results_nav)")
    p.add_argument("--config", choices=["cpu", "paper", "tiny"], default="cpu", help="every trainer's --config")
    p.add_argument("--episodes", type=positive, default=100, help="episodes per split (default 100)")
    p.add_argument("--seed", type=int, default=0, help="the evaluation episodes' seed (default 0)")
    add_arguments(p, "results/nav")
    p.add_argument("--docs", default="docs/results.md", help="the results page whose section this writes")
    p.add_argument("--no-docs", action="store_true", help="write table.md only, not the docs section")
    p.add_argument("--dry-run", action="store_true", help="print the training commands and stop")
    args = p.parse_args(argv)
    out = Path(args.out)
    if args.dry_run:
        for training in trainings(out, args.config):
            print(shlex.join(training.argv))
        return ""
    records = open_records(out, args.records, {"config": args.config, "seed": args.seed})
    env = os.environ | {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    run_trainings(trainings(out, args.config), out, records, jobs=args.jobs, env=env)
    results = {}
    for row in ROWS:
        results[row.label] = {s: evaluate_row(row, out, args.config, s, args.episodes, args.seed, records)
                              for s in SPLITS}
        print(row.label, {s: round(results[row.label][s]["success"], 3) for s in SPLITS}, flush=True)
    legend = (f"{args.episodes} episodes per split (seed {args.seed}), trainers' --config {args.config}; GP: goal "
              "progress, SR/OSR: (oracle) success rate, SPL, NE: navigation error.")
    text = legend + "\n\n" + table(results, out, args.config)
    (out / "table.md").write_text(text + "\n")
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    if not args.no_docs:
        docs = Path(args.docs)
        if curves(out, docs.parent / CURVES) is not None:
            text += f"\n\nThe trainings' curves (their `log.csv`):\n\n![Navigation training curves]({CURVES})"
        write_docs(docs, text)
    print(text)
    return text


if __name__ == "__main__":
    main()
