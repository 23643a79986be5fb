"""Produce docs/results.md: MOCA, its ablations and the Seq2Seq baseline, trained and evaluated in moca_sim.

Every step is a ``moca-sim`` command, and the table lists each one; each resumes where it stopped,
so running this again after an interruption continues (finished steps are skipped):

1. ``generate`` the dataset (train, valid_seen, valid_unseen; instance masks for the mask generator)
   and ``perception-frames`` (frames near objects of every class, for the mask generator);
2. ``train maskgen`` (ResNet-18 from scratch) and ``features`` (its frozen backbone on every frame);
3. ``train seq2seq``, ``train moca`` and MOCA's four training ablations;
4. ``eval`` each row's agent on valid_seen and valid_unseen (the two inference ablations and the
   oracle-perception rows reuse MOCA's and Seq2Seq's checkpoints), the random and expert-replay
   baselines as floor and ceiling, and the expert's actions with the mask generator's masks (the
   ceiling perception sets: ``expert-learned-masks``);
5. write the tables from the runs' ``summary.json`` and ``metrics.json`` into ``--doc``, between
   its ``results.py`` markers (the text around them is kept), each success rate with its Wilson 95 %
   interval, and beside the doc the training curves of the policies (``results_curves.png``) and of
   the mask generator (``results_maskgen_curve.png``) from their ``log.csv``.

What the tables are written from is kept in git as the run's records (``--records``, default
``results/alfred``; ``tools/run_records.py``): the evaluations' summaries and episodes, the trainings'
metrics and logs, the minutes each step took, and the dataset as an archive of its trajectories. A
fresh machine restores them first and runs only what the records lack: a step is done once its
records are, and a step whose records are done is run again only when a later step needs its
product (a checkpoint, the frames) and the machine lacks it. The reference checkpoints of
``agents/reference`` (made by this tool's own commands, their manifest says which) stand in for
the missing checkpoints of the steps that made them, so their rows are evaluated without training.

Up to ``--jobs`` commands run at once, each on one thread (on 2 cores, two one-thread jobs beat one
two-thread job: the models are small and their per-step overhead does not parallelise).

    python tools/results.py                 # everything, into out/results, then docs/results.md
    python tools/results.py --dry-run       # the commands, without running them
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_records import DATASET_ARCHIVE, archive_dataset, check_settings, restore, save  # noqa: E402

from moca_sim.eval.metrics import wilson_interval  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPLITS = ("valid_seen", "valid_unseen")


@dataclass(frozen=True)
class Row:
    """One line of the table: its label, the agent evaluated, and the training run it uses."""

    label: str
    agent: str
    run: str | None  # the policy run folder (None: nothing trained)
    train: tuple[str, ...] = ()  # moca-sim train arguments after the model name's position
    maskgen: bool = False  # evaluated with the mask generator's checkpoint (an agent with no policy)


#: The rows also evaluated subgoal by subgoal.
SUBGOAL_ROWS = ("Seq2Seq (Shridhar et al.)", "MOCA")
ROWS = (
    Row("Random (floor)", "random", None),
    Row("Seq2Seq (Shridhar et al.)", "seq2seq", "seq2seq", ("seq2seq",)),
    Row("MOCA", "moca", "moca", ("moca",)),
    Row("MOCA w/o dynamic filters", "moca", "moca_no_dynamic_filters", ("moca", "--ablation", "no-dynamic-filters")),
    Row("MOCA w/o policy/perception decoupling", "moca", "moca_no_decoupling", ("moca", "--ablation", "no-decoupling")),
    Row(
        "MOCA w/o object-centric masks (upsampling)",
        "moca",
        "moca_no_object_centric",
        ("moca", "--ablation", "no-object-centric"),
    ),
    Row("MOCA w/o instance association (random instance)", "moca-random-instance", "moca", ()),
    Row("MOCA w/o obstruction detection", "moca-no-obstruction", "moca", ()),
    Row("MOCA w/o colour swap", "moca", "moca_no_colour_swap", ("moca", "--ablation", "no-colour-swap")),
    Row("Seq2Seq with ground-truth masks", "seq2seq-oracle-masks", "seq2seq", ()),
    Row("MOCA with ground-truth masks", "moca-oracle-masks", "moca", ()),
    Row("Expert actions with learned masks (perception ceiling)", "expert-learned-masks", None, maskgen=True),
    Row("Expert replay (ceiling)", "expert", None),
)


@dataclass
class Job:
    """A command, the jobs it waits for, the file whose existence means it is done, what of it the records
    keep and what later jobs use of it."""

    name: str
    argv: list[str]
    done: Path
    after: tuple[str, ...] = ()
    threads: int = 1
    episodes: int | None = None  # an evaluation is done once its summary has this many episodes (or trials)
    count: str = "episodes"  # which of its summary's counts that is: "episodes", or "trials" with none missing
    records: tuple[Path, ...] = ()  # files and folders the records keep (none: a step made again on each machine)
    product: Path | None = None  # what later jobs use (None: its done file)
    then: Callable[[], None] | None = field(default=None, repr=False)  # run in this process once it is done
    process: subprocess.Popen | None = field(default=None, repr=False)
    started: float = 0.0

    def finished(self) -> bool:
        if not self.done.exists():
            return False
        if self.episodes is None:
            return True
        summary = json.loads(self.done.read_text())
        return summary.get(self.count, 0) >= self.episodes and (self.count == "episodes" or not summary["missing"])

    def available(self) -> bool:
        """Whether what later jobs use of this one is on this machine."""
        return self.finished() and (self.product is None or self.product.exists())


def to_run(jobs: list[Job]) -> list[Job]:
    """The jobs to run: those with records not finished (the records lack them), and every job they wait for,
    directly or not, whose product this machine lacks; in the order of ``jobs``. A job without records (frames,
    features) runs only for another."""
    by_name = {j.name: j for j in jobs}
    needed: set[str] = set()
    stack = [j for j in jobs if j.records and not j.finished()]
    while stack:
        job = stack.pop()
        if job.name not in needed:
            needed.add(job.name)
            stack += [by_name[a] for a in job.after if not by_name[a].available()]
    return [j for j in jobs if j.name in needed]


def _cli(*args: str) -> list[str]:
    return [str(Path(sys.executable).with_name("moca-sim")), *args]


def plan(args: argparse.Namespace) -> list[Job]:
    """Every job of the table, in an order that respects their dependencies."""
    out, data = Path(args.out), Path(args.out) / "data"
    maskgen = out / "maskgen" / "checkpoint.pt"
    jobs = [
        Job(
            "generate",
            _cli(
                "generate",
                "--out",
                str(data),
                "--train",
                str(args.train),
                "--valid-seen",
                str(args.valid),
                "--valid-unseen",
                str(args.valid),
                "--size",
                str(args.size),
                "--instance-masks",
                "--workers",
                str(args.jobs),
                "--quiet",
            ),
            out / "logs" / "generate.done",
            threads=args.jobs,
            records=(out / "logs" / "generate.done", out / DATASET_ARCHIVE),
            product=data / "progress.jsonl",
            then=lambda: archive_dataset(data, out / DATASET_ARCHIVE),
        ),
        Job(  # the frames, again, where the dataset came from its archive (trials already drawn are skipped)
            "render",
            _cli("render", "--data", str(data), "--instance-masks", "--workers", str(args.jobs), "--quiet"),
            out / "logs" / "render.done",
            ("generate",),
            threads=args.jobs,
        ),
        Job(
            "perception",
            _cli("perception-frames", "--data", str(data), "--split", "train", "--per-trial", str(args.per_trial),
                 "--workers", str(args.jobs), "--quiet"),
            out / "logs" / "perception.done",
            ("generate",),
            threads=args.jobs,
        ),
        Job(
            "maskgen",
            _cli("train", "maskgen", "--data", str(data), "--out", str(maskgen.parent), "--config", "cpu", "--quiet"),
            maskgen.parent / "metrics.json",
            ("perception", "render"),
            threads=args.jobs,
            records=_training_records(maskgen.parent),
            product=maskgen,
        ),
        Job(
            "features",
            _cli("features", "--data", str(data), "--maskgen", str(maskgen), "--quiet"),
            out / "logs" / "features.done",
            ("maskgen", "render"),
            threads=args.jobs,
        ),
    ]
    for row in ROWS:
        if row.train and not any(j.name == f"train:{row.run}" for j in jobs):
            jobs.append(
                Job(
                    f"train:{row.run}",
                    _cli(
                        "train",
                        row.train[0],
                        "--data",
                        str(data),
                        "--maskgen",
                        str(maskgen),
                        "--out",
                        str(out / "runs" / row.run),
                        "--config",
                        "cpu",
                        *row.train[1:],
                        "--quiet",
                    ),
                    out / "runs" / row.run / "metrics.json",
                    ("features",),
                    records=_training_records(out / "runs" / row.run),
                    product=out / "runs" / row.run / "checkpoint.pt",
                )
            )
    for row in ROWS:
        for split in SPLITS:
            argv = _cli("eval", "--agent", row.agent, "--data", str(data), "--split", split,
                        "--out", str(eval_dir(out, row, split)), "--max-episodes", str(args.episodes), "--quiet")
            after = ("generate",)
            if row.run:
                argv[-1:-1] = ["--checkpoint", str(out / "runs" / row.run / "checkpoint.pt")]
                after = (f"train:{row.run}",)
            elif row.maskgen:
                argv[-1:-1] = ["--checkpoint", str(maskgen)]
                after = ("maskgen",)
            jobs.append(Job(f"eval:{_slug(row.label)}:{split}", argv, eval_dir(out, row, split) / "summary.json", after,
                            episodes=args.episodes, records=_eval_records(eval_dir(out, row, split))))
    for row in ROWS:  # where the two agents part: ALFRED's subgoal evaluation (the expert up to each subgoal)
        if row.label in SUBGOAL_ROWS:
            for split in SPLITS:
                folder = eval_dir(out, row, split + "_subgoals")
                argv = _cli("eval", "--agent", row.agent, "--data", str(data), "--split", split, "--out", str(folder),
                            "--max-episodes", str(args.subgoal_trials), "--subgoals", "--checkpoint",
                            str(out / "runs" / row.run / "checkpoint.pt"), "--quiet")
                jobs.append(Job(f"subgoals:{_slug(row.label)}:{split}", argv, folder / "summary.json",
                                (f"train:{row.run}",), episodes=args.subgoal_trials, count="trials",
                                records=(folder / "summary.json", folder / "subgoals.jsonl")))
    return jobs


def _training_records(run: Path) -> tuple[Path, ...]:
    return run / "metrics.json", run / "log.csv", run / "tensorboard"


def _eval_records(folder: Path) -> tuple[Path, ...]:
    return folder / "summary.json", folder / "episodes.jsonl"


def displayed(job: Job) -> str:
    """A job's command as the table (and a reference's manifest) shows it: ``moca-sim …``."""
    return shlex.join([Path(job.argv[0]).name, *job.argv[1:]])


def install_references(jobs: list[Job], reference: Path = ROOT / "agents" / "reference") -> list[str]:
    """Copy each reference checkpoint whose manifest command is its job's to that job's missing product; the
    jobs whose product is now a reference (copied now or before). Such a job only evaluates (its run is
    complete), and the jobs waiting for it need not wait: its product is final."""
    for job, file in _references(jobs, reference):
        if not job.product.exists():
            job.product.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(reference / file, job.product)
    return referenced(jobs, reference)


def _references(jobs: list[Job], reference: Path) -> list[tuple[Job, str]]:
    """Each job whose command made a checkpoint of ``reference``, with that file's name."""
    manifest = json.loads((reference / "manifest.json").read_text()) if (reference / "manifest.json").exists() else {}
    by_command = {displayed(j): j for j in jobs if j.product is not None}
    return [(by_command[e["command"]], file) for file, e in manifest.items() if e["command"] in by_command]


def referenced(jobs: list[Job], reference: Path = ROOT / "agents" / "reference") -> list[str]:
    """The jobs whose product on this machine is the reference checkpoint their command made (its sha256)."""
    manifest = json.loads((reference / "manifest.json").read_text()) if (reference / "manifest.json").exists() else {}
    return [job.name for job, file in _references(jobs, reference) if job.product.exists()
            and hashlib.sha256(job.product.read_bytes()).hexdigest() == manifest[file]["sha256"]]


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label.lower()).strip("_")


def eval_dir(out: Path, row: Row, split: str) -> Path:
    return out / "eval" / _slug(row.label) / split


def run(jobs: list[Job], parallel: int, logs: Path, out: Path, records: Path | None = None,
        final: frozenset[str] = frozenset()) -> None:
    """Run the jobs :func:`to_run` picks, ``parallel`` at a time, each when the jobs it waits for are done
    (or are in ``final``: their product is already what they will leave), saving each one's records into
    ``records`` (and the minutes of every step) as it finishes."""
    logs.mkdir(parents=True, exist_ok=True)
    pending = to_run(jobs)
    done = {j.name for j in jobs if j not in pending}
    running: list[Job] = []
    print(f"{len(done)} of {len(jobs)} steps already done; {len(pending)} to run", flush=True)
    while pending or running:
        ready = [j for j in pending if all(a in done or a in final for a in j.after)]
        for job in sorted(ready, key=lambda j: not j.name.startswith(("eval:", "subgoals:"))):  # rows before training
            if sum(j.threads for j in running) + job.threads > max(parallel, job.threads):
                break
            env = dict(os.environ, OMP_NUM_THREADS=str(job.threads), MKL_NUM_THREADS=str(job.threads))
            job.process = subprocess.Popen(job.argv, stdout=(logs / f"{_slug(job.name)}.log").open("w"),
                                           stderr=subprocess.STDOUT, env=env, cwd=ROOT)
            job.started = time.perf_counter()
            pending.remove(job)
            running.append(job)
            print(f"[{time.strftime('%H:%M:%S')}] start {job.name}: {shlex.join(job.argv)}", flush=True)
        time.sleep(2)
        for job in [j for j in running if j.process.poll() is not None]:
            running.remove(job)
            minutes = (time.perf_counter() - job.started) / 60
            if job.process.returncode != 0:
                for other in running:
                    other.process.terminate()
                raise SystemExit(
                    f"{job.name} failed (exit {job.process.returncode}); see {logs / _slug(job.name)}.log, "
                    "then run this again to resume"
                )
            if job.done.suffix == ".done":
                job.done.write_text("")
            if job.then is not None:
                job.then()
            done.add(job.name)
            _record_time(logs / "minutes.json", job.name, minutes)
            if records is not None:
                save(out, records, (*job.records, logs / "minutes.json"))
            print(f"[{time.strftime('%H:%M:%S')}] done  {job.name} in {minutes:.1f} min", flush=True)


def _record_time(path: Path, name: str, minutes: float) -> None:
    times = json.loads(path.read_text()) if path.exists() else {}
    times[name] = round(minutes, 1)
    path.write_text(json.dumps(times, indent=1))


def _training_minutes(run: Path) -> str:
    """A training run's time in minutes over all its sessions: its metrics' ``train_seconds``, else the
    ``seconds`` of its ``log.csv``'s last row."""
    metrics = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").exists() else {}
    if "train_seconds" in metrics:
        return f"{metrics['train_seconds'] / 60:.1f}"
    log = run / "log.csv"
    rows = log.read_text().splitlines() if log.exists() else []
    if len(rows) < 2:
        return "–"
    seconds = dict(zip(rows[0].split(","), rows[-1].split(","))).get("seconds")
    return f"{float(seconds) / 60:.1f}" if seconds else "–"


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def success_interval(summary: dict) -> tuple[float, float] | None:
    """The Wilson 95 % interval of a summary's success rate: its ``success_rate_ci``, or for a summary
    written before it had one, from its ``episodes`` and ``success_rate`` (None without episodes)."""
    if summary.get("success_rate_ci") is not None:
        low, high = summary["success_rate_ci"]
        return low, high
    n, rate = summary.get("episodes", 0), summary.get("success_rate")
    if not n or rate is None:
        return None
    return wilson_interval(round(rate * n), n)


def sr_cell(summary: dict) -> str:
    """A summary's success rate in % with its 95 % interval: ``12.0 [7.0, 19.9]`` (– if not run)."""
    rate, interval = summary.get("success_rate"), success_interval(summary)
    if rate is None or interval is None:
        return _pct(rate)
    return f"{_pct(rate)} [{_pct(interval[0])}, {_pct(interval[1])}]"


#: The pictures written beside the doc: the policies' training curves and the mask generator's.
CURVES, MASKGEN_CURVE = "results_curves.png", "results_maskgen_curve.png"


def curve_pictures(out: Path, jobs: list[Job], folder: Path) -> list[str]:
    """Draw the training curves of the runs with a logged loss into ``folder``; the doc's lines showing them."""
    from agents.curves import plot_training_curves, read_curves  # matplotlib and torch: only when drawing

    lines = []
    policies = {j.name[6:]: j.done.parent for j in jobs if j.name.startswith("train:")}
    policies = {name: d for name, d in policies.items() if (d / "log.csv").is_file() and read_curves(d).get("loss")}
    if policies:
        plot_training_curves(policies, folder / CURVES, title="Policies (cpu config)")
        lines += ["", "Training curves of the policies (their `log.csv`; `tensorboard --logdir "
                  f"{out / 'runs'}` shows the same):", "", f"![Training curves of the policies]({CURVES})"]
    maskgen = out / "maskgen"
    if (maskgen / "log.csv").is_file() and read_curves(maskgen).get("loss"):
        plot_training_curves({"mask generator": maskgen}, folder / MASKGEN_CURVE, title="Mask generator")
        lines += ["", "The mask generator's training loss:", "",
                  f"![Training loss of the mask generator]({MASKGEN_CURVE})"]
    return lines


#: Classes shown in the mask generator's per-class table: those with at least this many instances in a split.
MIN_CLASS_INSTANCES = 20


def maskgen_breakdown(metrics: dict) -> list[str]:
    """The mask generator's recall and precision at IoU 0.5 by mask size and by class, per split."""
    splits = [s for s in SPLITS if "by_size" in metrics.get(s, {})]
    if not splits:
        return []
    lines = ["", "By mask size (recall / precision at IoU 0.5, instances in brackets):", "",
             "| split | " + " | ".join(metrics[splits[0]]["by_size"]) + " |", "|---|" + "---|" * 3]
    for split in splits:
        cells = [f"{v['recall50']:.2f} / {v['precision50']:.2f} ({v['n_instances']})"
                 for v in metrics[split]["by_size"].values()]
        lines.append(f"| {split} | " + " | ".join(cells) + " |")
    classes = sorted({c for s in splits for c, v in metrics[s]["by_class"].items()
                      if v["n_instances"] >= MIN_CLASS_INSTANCES})
    lines += ["", f"By class (classes with at least {MIN_CLASS_INSTANCES} instances in a split; recall / precision):",
              "", "| class | " + " | ".join(splits) + " |", "|---|" + "---|" * len(splits)]
    for c in classes:
        cells = []
        for split in splits:
            v = metrics[split]["by_class"].get(c)
            cells.append("–" if v is None else f"{v['recall50']:.2f} / {v['precision50']:.2f} ({v['n_instances']})")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def table(args: argparse.Namespace, jobs: list[Job], pictures: Path | None = None) -> str:
    """The tables of docs/results.md from the finished runs (rows not yet run show –); with
    ``pictures`` (the doc's folder) also the training curves, drawn there (:func:`curve_pictures`)."""
    out = Path(args.out)
    minutes = (
        json.loads((out / "logs" / "minutes.json").read_text()) if (out / "logs" / "minutes.json").exists() else {}
    )
    lines = [
        "Written by `python tools/results.py` from the runs it made; every number below is what those runs gave.",
        "SR: task success rate, with its Wilson 95 % interval in brackets; GC: goal-condition success rate;",
        "PLW: weighted by path length (ALFRED's leaderboard metrics, `docs/evaluation.md`). All in %.",
        "Evaluated on the first "
        f"{args.episodes} trials of each split, annotation 0, ALFRED's limits (1000 steps, 10 failures).",
        "Train min: the policy's training time on 2 shared cores (two runs at a time, sometimes beside the "
        "test suite).",
        "",
        "| Agent | seen SR | seen PLW SR | seen GC | seen PLW GC | "
        "unseen SR | unseen PLW SR | unseen GC | unseen PLW GC | train min |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        cells = []
        for split in SPLITS:
            path = eval_dir(out, row, split) / "summary.json"
            s = json.loads(path.read_text()) if path.exists() else {}
            cells += [sr_cell(s)] + [
                _pct(s.get(k)) for k in ("plw_success_rate", "goal_condition_rate", "plw_goal_condition_rate")
            ]
        train = "–"
        if row.run and (out / "runs" / row.run / "metrics.json").exists():
            train = f"{json.loads((out / 'runs' / row.run / 'metrics.json').read_text())['train_seconds'] / 60:.1f}"
        lines.append(f"| {row.label} | " + " | ".join(cells) + f" | {train} |")
    lines += [
        "",
        "How the episodes ended (mean over the episodes of each split):",
        "",
        "| Agent | seen episodes | seen steps | seen failed actions | "
        "unseen episodes | unseen steps | unseen failed actions |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in ROWS:
        cells = []
        for split in SPLITS:
            path = eval_dir(out, row, split) / "summary.json"
            s = json.loads(path.read_text()) if path.exists() else {}
            cells += [str(s.get(k, "–")) for k in ("episodes", "mean_steps", "failures_per_episode")]
        lines.append(f"| {row.label} | " + " | ".join(cells) + " |")
    lines += ["", "Interactions (all episodes of both splits): how many the agent tried, how many succeeded, and for "
              "object-centric agents how often the mask generator found no instance of the class the agent chose: "
              "then the region around that class's probability peak stands in, or, with no peak, an empty mask "
              "(a failed step):", "",
              "| Agent | interactions | succeeded | class not detected: peak region | class not detected: empty mask |",
              "|---|---|---|---|---|"]
    for row in ROWS:
        tried = ok = peak = empty = 0
        for split in SPLITS:
            log = eval_dir(out, row, split) / "episodes.jsonl"
            for line in log.read_text().splitlines() if log.exists() else []:
                for a in json.loads(line).get("actions", []):
                    if a["mask"] is not None or "note" in a:
                        tried += 1
                        ok += a["success"]
                        peak += "not detected: its peak region" in a.get("note", "")
                        empty += a.get("note", "").endswith("not detected")
        if tried:
            lines.append(
                f"| {row.label} | {tried} | {ok} ({100 * ok / tried:.1f} %) | "
                f"{peak} ({100 * peak / tried:.1f} %) | {empty} ({100 * empty / tried:.1f} %) |"
            )
    subgoal_rows = [(row, split) for row in ROWS if row.label in SUBGOAL_ROWS for split in SPLITS]
    found = {(row.label, split): json.loads(p.read_text()) for row, split in subgoal_rows
             if (p := eval_dir(out, row, split + "_subgoals") / "summary.json").exists()}
    if found:
        types = sorted({t for s in found.values() for t in s["subgoals"]})
        lines += [
            "",
            "Subgoal evaluation (ALFRED's: the expert up to each subgoal, then the agent alone; success in %, "
            "subgoals in brackets):",
            "",
            "| Agent | split | " + " | ".join(types) + " |",
            "|---|---|" + "---|" * len(types),
        ]
        for (label, split), s in found.items():
            cells = [
                f"{100 * s['subgoals'][t]['success_rate']:.1f} ({s['subgoals'][t]['episodes']})"
                if t in s["subgoals"]
                else "–"
                for t in types
            ]
            lines.append(f"| {label} | {split} | " + " | ".join(cells) + " |")
    lines += ["", "## Data, mask generator and training", ""]
    data = out / "data"
    counts = {s: len(list((data / s).glob("*/trial_*"))) for s in ("train", *SPLITS)} if data.is_dir() else {}
    lines.append("Dataset: " + ", ".join(f"{n} {s} trials" for s, n in counts.items()) +
                 f", {args.size}×{args.size} frames with instance masks, 3 language annotations per trial.")
    if (data / "summary.json").exists():
        g = json.loads((data / "summary.json").read_text())
        lines.append(
            f"The expert discarded {g['expert_discarded']} of {g['expert_tasks_tried']} sampled tasks; demonstrations "
            f"average {g['mean_low_actions']} low-level actions."
        )
    mg = out / "maskgen" / "metrics.json"
    if mg.exists():
        m = json.loads(mg.read_text())
        lines += [
            "",
            f"Mask generator (ResNet-18 at half width with a stride-2 refinement path, {args.size}×{args.size}, "
            f"trained from scratch on every 4th trial frame and {args.per_trial} perception frames per train trial: "
            f"{m['step']} steps, {m['epoch']} epochs; {_training_minutes(mg.parent)} min of training), on the valid "
            "splits' "
            "trial frames (what the agents see):",
            "",
            "| split | frames | semantic mIoU | instance mean best IoU | recall@0.5 | precision@0.5 |",
            "|---|---|---|---|---|---|",
        ]
        for split in SPLITS:
            if split in m:
                q = m[split]
                lines.append(
                    f"| {split} | {q['n_frames']} | {q['semantic_miou']:.3f} | {q['instance_mean_best_iou']:.3f} | "
                    f"{q['instance_recall50']:.3f} | {q['instance_precision50']:.3f} |"
                )
        lines += maskgen_breakdown(m)
    lines += [
        "",
        "Policies (`cpu` config of `agents/imitation/train.py`; valid_seen teacher-forced after the last epoch):",
        "",
        "| run | parameters | steps | epochs | train min | valid loss | valid action accuracy |",
        "|---|---|---|---|---|---|---|",
    ]
    for job in jobs:
        if job.name.startswith("train:") and job.finished():
            m = json.loads(job.done.read_text())
            lines.append(
                f"| {job.name[6:]} | {m['parameters']:,} | {m['step']} | {m['epoch']} | "
                f"{m['train_seconds'] / 60:.1f} | "
                f"{m.get('valid_loss', float('nan')):.3f} | {100 * m.get('valid_action_accuracy', 0):.1f} % |"
            )
    if pictures is not None:
        lines += curve_pictures(out, jobs, pictures)
    lines += ["", "## Commands", "", "Each step, in order (`python tools/results.py` runs them, two at a time), with "
              "the wall-clock minutes of the run that finished it (a step resumed across sessions: its last part):", ""]
    references = set(referenced(jobs))
    for job in jobs:
        took = f" ({minutes[job.name]} min)" if job.name in minutes else ""
        if job.name in references:  # its checkpoint came from agents/reference: the run only evaluated it
            took = f" (checkpoint from `agents/reference`{'; ' + took[2:-1] + ' to evaluate it' if took else ''})"
        lines.append(f"- `{displayed(job)}`{took}")
    return "\n".join(lines) + "\n"


BEGIN, END = "<!-- results.py: begin -->", "<!-- results.py: end -->"


def write_doc(path: Path, tables: str) -> None:
    """Put ``tables`` between the BEGIN and END markers of ``path``, keeping the hand-written text around them."""
    text = path.read_text() if path.exists() else ""
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
    else:
        head, tail = text, ""
    path.write_text(f"{head}{BEGIN}\n{tables}{END}{tail}")


def settings(args: argparse.Namespace) -> dict:
    """The options that decide what the records hold: runs with other values cannot share them."""
    return {"train": args.train, "valid": args.valid, "size": args.size, "per_trial": args.per_trial}


def parser() -> argparse.ArgumentParser:
    """The command line of this tool."""
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/results", help="where every run goes (default out/results)")
    p.add_argument("--records", default="results/alfred",
                   help="the run's records, kept in git: restored into --out first, each step's added as it "
                        "finishes (default results/alfred; '' for none)")
    p.add_argument("--train", type=int, default=1500, help="train trials (default 1500)")
    p.add_argument("--valid", type=int, default=100, help="valid_seen and valid_unseen trials each (default 100)")
    p.add_argument("--size", type=int, default=128, help="frame size (default 128)")
    p.add_argument("--per-trial", type=int, default=8,
                   help="perception frames rendered per train trial for the mask generator (default 8)")
    p.add_argument("--episodes", type=int, default=100,
                   help="episodes evaluated per split (default 100; a larger number later adds episodes to the runs)")
    p.add_argument("--subgoal-trials", type=int, default=100,
                   help="trials per split whose every subgoal is evaluated, for Seq2Seq and MOCA (default 100: "
                        "every task type; the first trials of a split are all of one)")
    p.add_argument("--jobs", type=int, default=2, help="commands at once (default 2, one per core)")
    p.add_argument("--doc", default="docs/results.md", help="the table to write (default docs/results.md)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the commands, each marked done or to do by what --out holds now, and exit")
    p.add_argument("--table-only", action="store_true", help="write the table from the runs done so far, run nothing")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    out, records = Path(args.out), Path(args.records) if args.records else None
    jobs = plan(args)
    if args.dry_run:  # writes nothing: what --out holds now decides what is done
        chosen = to_run(jobs)
        for job in jobs:
            print(("to do " if job in chosen else "done  ") + shlex.join(job.argv))
        return 0
    if records is not None:
        check_settings(records, settings(args))
        restored = restore(out, records)
        if restored:
            print(f"restored {len(restored)} recorded files from {records} into {out}")
    if not args.table_only:
        final = install_references(jobs)
        for name in final:
            print(f"{name}: the reference checkpoint of agents/reference stands in for its training")
        run(jobs, args.jobs, out / "logs", out, records, frozenset(final))
    write_doc(Path(args.doc), table(args, jobs, Path(args.doc).parent))
    print(f"wrote {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
