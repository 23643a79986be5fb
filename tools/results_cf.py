"""The speaker and counterfactual results table: the navigation policy trained by imitation (IL) and by IL+RL,
as a baseline, with speaker augmentation, with counterfactual feature interpolation and with re-rendered
counterfactual houses, on valid_seen and valid_unseen, with the seen–unseen gap; written into its own section
of docs/results.md.

Every row is one ``moca-sim train`` command (listed in the table); the speaker is trained first (its BLEU-4 and
CIDEr-D on both splits are in the legend). Rows are evaluated greedily on the first ``--episodes`` episodes of
seed ``--seed`` of each split by ``tools/results_nav.py``'s resumable evaluation (``eval/<row>/<split>.jsonl``).
All rows use R2R-like route instructions (``instruction_style="route"``), which the speaker writes, and student
forcing (the policy walks its own sampled actions, labelled by the teacher): on these houses teacher-forced Seq2Seq
does not beat the random floor on valid_unseen goal progress (``tools/results_nav.py``'s table), student-forced does.
Every row is evaluated twice: as it is, and with obstruction detection at test (``OBSTRUCTION_ROWS``,
``eval/<row>_obstruction/``: the policies do not see a blocked move). Below the table, each row's goal progress
against its regime's baseline, paired over the same episodes, and the change of the seen–unseen gap, each with
its 95 % interval, for both evaluations.

Everything resumes, on this machine and the next: two trainings run at a time (``--jobs``; the augmented rows wait
for the speaker), a trainer continues from its checkpoint and is skipped once its ``metrics.json`` exists, and
the run's records (``--records``, default ``results/cf``, kept in git: ``tools/run_records.py``) get each
training's folder as the trainer writes it and every evaluated episode; a fresh ``--out`` is filled from them.

    python tools/results_cf.py                          # --config cpu, 100 episodes per split
    python tools/results_cf.py --config tiny --episodes 2 --out out/results_cf_tiny --records '' --no-docs  # smoke
    python tools/results_cf.py --dry-run                # the commands only
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import json
import os
import shlex
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_sections  # noqa: E402
from results_nav import COLUMNS, SPLITS, Row, episode_values, evaluate_row, interval  # noqa: E402
from run_records import Training, add_arguments, open_records, positive, run_trainings  # noqa: E402

SPEAKER = "speaker"
#: The IL+RL rows' λ (the paper's, section 4.1).
RL_WEIGHT = "5"
_VARIANTS = (("baseline", ()), ("+ speaker augmentation", ("--augment", "{runs}/speaker/checkpoint.pt")),
             ("+ counterfactual interpolation", ("--counterfactual", "interp")),
             ("+ re-rendered counterfactuals", ("--counterfactual", "rerender")))
ROWS = tuple(Row(f"{regime} {label}", f"{tag}_{k}", ("nav-il", "--instruction-style", "route", "--forcing", "student",
                                                      *args,
                                                      *(("--rl-weight", RL_WEIGHT) if rl else ())))
             for regime, tag, rl in (("IL", "il", False), ("IL+RL", "ilrl", True))
             for k, (label, args) in enumerate(_VARIANTS))
#: The same rows evaluated with obstruction detection at test (:class:`agents.nav.agent.GreedyAction`): the
#: policies do not see whether a move was blocked, and their greedy walks can stay against a wall.
OBSTRUCTED = ", obstruction detection at test"
OBSTRUCTION_ROWS = tuple(replace(row, label=row.label + OBSTRUCTED, obstruction=True) for row in ROWS)
BEGIN, END = "<!-- results_cf: begin -->", "<!-- results_cf: end -->"


def _cli(*args: str) -> list[str]:
    return [str(Path(sys.executable).with_name("moca-sim")), *args]


def commands(out: Path, config: str) -> dict[str, list[str]]:
    """Each run's training command, the speaker's first, by run folder."""
    runs = out / "runs"
    cmds = {SPEAKER: _cli("train", "speaker", "--config", config, "--out", str(runs / SPEAKER), "--quiet")}
    for row in ROWS:
        extra = [a.replace("{runs}", str(runs)) for a in row.train[1:]]
        cmds[row.run] = _cli("train", "nav-il", "--config", config, "--out", str(runs / row.run), *extra, "--quiet")
    return cmds


def trainings(out: Path, cmds: dict[str, list[str]]) -> list[Training]:
    """The speaker's training and every row's; the rows that augment with the speaker's paths wait for it."""
    runs = out / "runs"
    return [Training(runs / run, tuple(argv), (runs / SPEAKER,) if "--augment" in argv else ())
            for run, argv in cmds.items()]


def _gap(results: dict, key: str) -> float:
    return results["valid_seen"][key] - results["valid_unseen"][key]


def table(results: dict, out: Path, cmds: dict) -> str:
    head = ["model"] + [f"{name} {s.split('_')[1]}" for _, name in COLUMNS[:2] for s in SPLITS] + \
        ["SPL seen", "SPL unseen", "SR gap", "GP gap", "training", "command"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 2) + "---|"]
    for row in ROWS + OBSTRUCTION_ROWS:
        r = results[row.label]
        cells = [row.label] + [f"{r[s][k]:.2f}" for k, _ in COLUMNS[:2] for s in SPLITS]
        cells += [f"{r[s]['spl']:.2f}" for s in SPLITS]
        cells += [f"{_gap(r, 'success'):.2f}", f"{_gap(r, 'goal_progress'):.2f}"]
        metrics = json.loads((out / "runs" / row.run / "metrics.json").read_text())
        cells.append(f"{metrics['train_seconds'] / 60:.1f} min")
        cells.append("`" + shlex.join(["moca-sim", *cmds[row.run][1:]]) + "`"
                     + ("  (evaluated with obstruction detection)" if row.obstruction else ""))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def gap_change(seen: tuple[list[float], list[float]], unseen: tuple[list[float], list[float]], z: float = 1.96
               ) -> tuple[float, float, float]:
    """How much a row changes the seen–unseen gap against its baseline, ``(row − baseline on seen) − (row −
    baseline on unseen)`` (negative: narrower), from each split's (row, baseline) values on the same episodes,
    with its normal interval at ``z`` (each split's difference paired, the two splits independent)."""
    d_seen, d_unseen = (np.subtract(row, base) for row, base in (seen, unseen))
    change = float(d_seen.mean() - d_unseen.mean())
    half = z * float(np.sqrt(d_seen.var(ddof=1) / len(d_seen) + d_unseen.var(ddof=1) / len(d_unseen)))
    return change, change - half, change + half


def paired_rows(out: Path, episodes: int, rows: tuple[Row, ...] = ROWS) -> dict[str, dict]:
    """Each variant of ``rows`` (:data:`ROWS` or :data:`OBSTRUCTION_ROWS`) against its regime's baseline in the
    same rows on the same episodes, by label: ``regime``, ``baseline`` (its label), per split the paired difference
    (mean, 95 % interval; :func:`moca_sim.eval.metrics.paired_difference`) and ``gap``, the change of the seen–unseen
    gap (:func:`gap_change`)."""
    from moca_sim.eval.metrics import paired_difference

    paired = {}
    for regime in ("IL", "IL+RL"):
        base = next(row for row in rows if row.label.startswith(f"{regime} baseline"))
        for row in rows:
            if row.label.startswith(regime + " +"):
                pairs = {s: (episode_values(out, row.key, s, episodes), episode_values(out, base.key, s, episodes))
                         for s in SPLITS}
                paired[row.label] = {"regime": regime, "baseline": base.label,
                                     "gap": gap_change(pairs["valid_seen"], pairs["valid_unseen"])} | {
                    s: paired_difference(*pairs[s]) for s in SPLITS}
    return paired


def paired_table(paired: dict[str, dict]) -> str:
    """:func:`paired_rows` as a markdown table."""
    lines = ["| GP minus the regime's baseline (m, mean [95 % interval]) | valid_seen | valid_unseen | gap change |",
             "|---|---:|---:|---:|"]
    lines += [f"| {label} | " + " | ".join(interval(r[k]) for k in (*SPLITS, "gap")) + " |"
              for label, r in paired.items()]
    return "\n".join(lines)


def note(paired: dict[str, dict], results: dict) -> str:
    """Each regime's baseline gap (from ``results``: label → split → summary), which variant narrows the seen–unseen
    goal-progress gap most, read from the paired gap change: named as narrowing only where the gap shrinks, with a
    word where its interval holds 0; then the variants that raise goal progress on both splits (both intervals
    above 0)."""
    def variant(label: str, regime: str) -> str:
        return label[len(regime) + 1:].removesuffix(OBSTRUCTED)

    parts = []
    for regime in ("IL", "IL+RL"):
        rows = {label: r for label, r in paired.items() if r["regime"] == regime}
        best = min(rows, key=lambda label: rows[label]["gap"][0])
        base = results[rows[best]["baseline"]]
        change, name = rows[best]["gap"], variant(best, regime)
        if change[0] >= 0:
            text = f"no variant narrows the GP gap (the smallest change, {name}: {interval(change)} m)"
        else:
            text = f"{name} narrows the GP gap most, by {-change[0]:.2f} m ({interval(change)})"
            if change[2] >= 0:
                text += ", an interval that holds 0"
        both = [variant(label, regime) for label, r in rows.items() if all(r[s][1] > 0 for s in SPLITS)]
        text += "; " + (f"raising GP on both splits: {', '.join(both)}" if both else
                        "none raises GP on both splits beyond its interval")
        parts.append(f"{regime} (the baseline's GP gap {_gap(base, 'goal_progress'):+.2f} m, SR gap "
                     f"{_gap(base, 'success'):+.2f}): {text}")
    return ". ".join(parts) + "."


def write_section(path: Path, text: str) -> None:
    """Put ``text`` between this tool's markers in ``path`` (appended with them the first time), atomically."""
    doc_sections.write_section(path, text, BEGIN, END,
                               "## Speaker augmentation and counterfactual training (issue 17)")


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--out", default="out/results_cf", help="runs, evaluations and table.md (default out/results_cf)")
    p.add_argument("--config", choices=["cpu", "paper", "tiny"], default="cpu", help="every trainer's --config")
    p.add_argument("--episodes", type=positive, default=100, help="episodes per split (default 100)")
    p.add_argument("--seed", type=int, default=0, help="the evaluation episodes' seed (default 0)")
    add_arguments(p, "results/cf")
    p.add_argument("--docs", default="docs/results.md", help="the results page whose section this writes")
    p.add_argument("--no-docs", action="store_true", help="write table.md only, not the docs section")
    p.add_argument("--dry-run", action="store_true", help="print the training commands and stop")
    args = p.parse_args(argv)
    out = Path(args.out)
    cmds = commands(out, args.config)
    if args.dry_run:
        for argv_ in cmds.values():
            print(shlex.join(argv_))
        return ""
    records = open_records(out, args.records, {"config": args.config, "seed": args.seed})
    env = os.environ | {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    run_trainings(trainings(out, cmds), out, records, jobs=args.jobs, env=env)
    results = {}
    for row in ROWS + OBSTRUCTION_ROWS:
        results[row.label] = {s: evaluate_row(row, out, args.config, s, args.episodes, args.seed, records)
                              for s in SPLITS}
        print(row.label, {s: round(results[row.label][s]["success"], 3) for s in SPLITS}, flush=True)
    speaker = json.loads((out / "runs" / SPEAKER / "metrics.json").read_text())
    legend = (f"{args.episodes} episodes per split (seed {args.seed}), trainers' --config {args.config}, route "
              f"instructions; GP: goal progress (m), SR: success rate, SPL; gap: seen minus unseen. The speaker "
              f"(`{shlex.join(['moca-sim', *cmds[SPEAKER][1:]])}`): BLEU-4 "
              f"{speaker['valid_seen_bleu4']:.3f} seen / {speaker['valid_unseen_bleu4']:.3f} unseen, CIDEr-D "
              f"{speaker['valid_seen_cider']:.3f} / {speaker['valid_unseen_cider']:.3f}. The rows marked \"obstruction "
              "detection at test\" are the same checkpoints with each greedy action passed through MOCA's rule (a "
              "MoveAhead repeated on an unchanged view becomes the likelier rotation): the policies do not see "
              "whether a move was blocked, and without it their greedy walks can stay against a wall.")
    paired, obstructed = paired_rows(out, args.episodes), paired_rows(out, args.episodes, OBSTRUCTION_ROWS)
    text = (legend + "\n\n" + table(results, out, cmds) + "\n\n"
            + "Each row against its regime's baseline on the same episodes (gap change: the row's seen–unseen GP gap "
            + "minus the baseline's; negative: narrower):\n\n" + paired_table(paired) + "\n\n" + note(paired, results)
            + "\n\nThe same with obstruction detection at test (each row against its regime's baseline with it):\n\n"
            + paired_table(obstructed) + "\n\n" + note(obstructed, results))
    (out / "table.md").write_text(text + "\n")
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    if not args.no_docs:
        write_section(Path(args.docs), text)
    print(text)
    return text


if __name__ == "__main__":
    main()
