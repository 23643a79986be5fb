"""SCoA end to end on the tiny setup (one kitchen, 40×40 frames, an untrained seeded detector): training by IL then
IL + A2C, resuming exactly, evaluating with every gate, oracle-free self-Q&A, the trace ``moca-sim viz`` draws,
the trainer's registration and the results tool's dry run and docs section."""

import importlib.util
import csv
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from agents.scoa.agent import evaluate_episode, evaluate_policy, load_scoa, trained_env, write_trace
from agents.scoa.baselines import GATES, Gate
from agents.scoa.config import TINY
from agents.scoa.episode import EpisodeMode
from agents.scoa.train import train_scoa
from moca_sim import plugins
from moca_sim.errors import InvalidValueError

ROOT = Path(__file__).parents[3]
TINY_RUN = replace(TINY, valid_split=None)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("scoa")
    metrics = train_scoa(out / "straight", TINY_RUN, progress=False)
    yield out, metrics
    torch.set_num_threads(threads)


def test_tiny_training_runs_imitation_then_a2c_and_writes_its_run(trained):
    out, metrics = trained
    run = out / "straight"
    assert metrics["updates"] == 4 and metrics["episodes"] == 4
    rows = (run / "log.csv").read_text().splitlines()
    assert len(rows) == 5
    header = rows[0].split(",")
    actor = [float(r.split(",")[header.index("actor_loss")]) for r in rows[1:]]
    assert actor[:2] == [0.0, 0.0] and any(a != 0.0 for a in actor[2:])  # IL updates, then IL + A2C
    assert all(float(r.split(",")[header.index("nav_loss")]) > 0 for r in rows[1:])
    policy, views, ckpt = load_scoa(run / "checkpoint.pt")
    assert ckpt["kind"] == "scoa" and ckpt["state"]["step"] == 4
    assert json.loads((run / "metrics.json").read_text())["train_gate"] == "learned"


def test_imitation_only_stops_where_the_rl_phase_begins(tmp_path, capsys):
    from moca_sim.cli import main

    assert main(["train", "scoa", "--config", "tiny", "--out", str(tmp_path / "il"), "--imitation-only",
                 "--quiet"]) == 0
    rows = list(csv.DictReader((tmp_path / "il" / "log.csv").open()))
    assert len(rows) == TINY.il_updates and all(float(r["actor_loss"]) == 0.0 for r in rows)
    capsys.readouterr()
    assert main(["train", "scoa", "--config", "tiny", "--out", str(tmp_path / "x"), "--imitation-only",
                 "--max-updates", "3"]) != 0
    assert "drop --max-updates 3 or --imitation-only" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_the_rl_phase_runs_at_its_own_rate_and_the_best_validation_is_kept(tmp_path):
    run = tmp_path / "validated"
    config = replace(TINY, valid_every=1, rl_lr=1e-4)
    metrics = train_scoa(run, config, progress=False)
    rows = list(csv.DictReader((run / "log.csv").open()))
    progress = [float(r["valid_goal_progress"]) for r in rows]
    best = max(range(len(progress)), key=lambda k: (progress[k], -k))  # the first of the best
    assert metrics["best_step"] == best + 1 and metrics["best_valid_goal_progress"] == pytest.approx(progress[best])
    _, _, kept = load_scoa(run / "best.pt")
    assert kept["state"]["step"] == best + 1
    _, _, last = load_scoa(run / "checkpoint.pt")
    assert [g["lr"] for g in last["optimizer"]["param_groups"]] == [1e-4]  # TINY's lr is 3e-3; RL ran at rl_lr


def test_a_stopped_run_resumes_to_the_same_weights(trained):
    out, _ = trained
    train_scoa(out / "resumed", replace(TINY_RUN, max_updates=3), progress=False)
    train_scoa(out / "resumed", TINY_RUN, progress=False)
    a, _, _ = load_scoa(out / "straight" / "checkpoint.pt")
    b, _, _ = load_scoa(out / "resumed" / "checkpoint.pt")
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(x, y), name
    with pytest.raises(InvalidValueError, match="was trained with lr=0.003, not 0.1"):
        train_scoa(out / "resumed", replace(TINY_RUN, lr=0.1), progress=False)


def test_every_gate_evaluates_oracle_free_and_the_trace_draws(trained, tmp_path):
    out, _ = trained
    policy, views, ckpt = load_scoa(out / "straight" / "checkpoint.pt")
    env = trained_env(ckpt).make()
    try:
        asked = {}
        for gate in GATES:
            result = evaluate_episode(env, policy, views, 0, 0, EpisodeMode(gate=Gate(gate, rate=0.5)))
            m = result.metrics
            asked[gate] = (m["questions"], m["decisions"])
            assert m["questions"] == sum(s.asked for s in result.trace)
            assert m["asking_rate"] == m["questions"] / m["decisions"]
            assert all(s.self_answer and s.answer in ("Yes.", "No.") for s in result.trace if s.asked)
            assert 0 <= m["answers_closer"] <= m["questions"]
        assert asked["never"][0] == 0
        assert asked["always"][0] == asked["always"][1]  # the target's questions are always there to ask
        with_oracle = evaluate_episode(env, policy, views, 0, 0,
                                       EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True))
        assert all(not s.self_answer and s.answer for s in with_oracle.trace)
        trace = write_trace(env, with_oracle, tmp_path / "trace.json")
    finally:
        env.close()
    steps = json.loads(trace.read_text())["steps"]
    assert steps[0]["question"] and steps[0]["answer"] and 0 < steps[0]["gate_probability"] < 1
    video = subprocess.run([sys.executable, "-m", "moca_sim.cli", "viz", "--nav-trace", str(trace), "--out",
                            str(tmp_path / "trace.mp4")], capture_output=True, text=True)
    assert video.returncode == 0, video.stderr
    assert Path(video.stdout.split("wrote ")[1].strip()).stat().st_size > 0


def test_training_episodes_mix_the_oracle_answers_with_self_answers_at_the_oracle_share(trained):
    from agents import runs
    from agents.scoa.episode import run_episode

    policy, views, ckpt = load_scoa(trained[0] / "straight" / "checkpoint.pt")
    env = trained_env(ckpt).make()
    try:
        def answered(share: float) -> list[bool]:
            mode = EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True, actions="sample", learn=True,
                               oracle_share=share)
            result = run_episode(env, policy, views, 0, 0, mode, runs.seeded_generator(0, 0, 0))
            return [s.self_answer for s in result.trace if s.asked]

        assert not any(answered(1.0)) and all(answered(0.0)) and answered(0.0)
        mixed = answered(0.5)
        assert any(mixed) and not all(mixed) and mixed == answered(0.5)  # drawn from the episode's noise
    finally:
        env.close()
    with pytest.raises(InvalidValueError, match=r"oracle_share must be a number in \[0, 1\], got 1.5"):
        EpisodeMode(answers="oracle", oracle=True, oracle_share=1.5)
    with pytest.raises(InvalidValueError, match="oracle_share 0.5 needs the oracle's answers"):
        EpisodeMode(oracle_share=0.5)


def test_the_oracle_answers_the_target_questions_with_their_text_and_whether_it_confirms(trained):
    from agents.scoa.candidates import candidates
    from agents.scoa.env import OracleLink, target_class

    _, _, ckpt = load_scoa(trained[0] / "straight" / "checkpoint.pt")
    env = trained_env(ckpt).make()
    try:
        env.reset(seed=0, options={"episode_index": 0})
        cands = candidates(target_class(env), [], 6)
        answers = [OracleLink(env).answer(cands, i) for i in range(len(cands))]
    finally:
        env.close()
    assert len(answers) == 4 and sum(yes for _, yes in answers) >= 1  # one of the four ways begins the path
    assert all((text == "Yes.") == yes for text, yes in answers)
    assert any(text.startswith("No, go ") for text, _ in answers)  # the text says the way; the state gets its no


def test_obstruction_detection_turns_a_blocked_move_into_the_likelier_rotation(trained, monkeypatch):
    from moca_sim.envs.vdn import MOVES

    out, _ = trained
    policy, views, ckpt = load_scoa(out / "straight" / "checkpoint.pt")
    advance, ahead = policy.advance, MOVES.index("MoveAhead")

    def always_ahead(*args):  # the policy's own logits with MoveAhead far ahead of the rest
        logits, value, state = advance(*args)
        return logits + 100.0 * torch.nn.functional.one_hot(torch.tensor(ahead), len(MOVES)), value, state

    monkeypatch.setattr(policy, "advance", always_ahead)
    env = trained_env(ckpt).make()
    plain = evaluate_episode(env, policy, views, 0, 0, EpisodeMode(gate=Gate("never")))
    # without it the walk runs into a wall and stays there: fewer cells than moves
    assert {s.action for s in plain.trace} == {ahead} and len(set(env.unwrapped.cells)) < len(plain.trace)
    detected = evaluate_episode(env, policy, views, 0, 0, EpisodeMode(gate=Gate("never"), obstruction=True))
    actions = [MOVES[s.action] for s in detected.trace]
    env.close()
    turns = [k for k, a in enumerate(actions) if a != "MoveAhead"]
    assert turns and all(actions[k] in ("RotateLeft", "RotateRight") and actions[k - 1] == "MoveAhead" for k in turns)
    with pytest.raises(InvalidValueError, match="obstruction detection restricts greedy actions; got actions='sample'"):
        EpisodeMode(actions="sample", obstruction=True)


def test_the_summary_counts_the_questions(trained):
    out, _ = trained
    policy, views, ckpt = load_scoa(out / "straight" / "checkpoint.pt")
    scores, summary = evaluate_policy(policy, views, trained_env(ckpt), 2, 0, EpisodeMode(gate=Gate("always")))
    assert summary["episodes"] == 2
    assert summary["questions_per_episode"] == sum(s["questions"] for s in scores) / 2
    assert summary["asking_rate"] == 1.0


def test_the_trainer_is_registered():
    assert "scoa" in plugins.commands(plugins.TRAINERS)


def _results_tool():
    spec = importlib.util.spec_from_file_location("results_scoa", ROOT / "tools" / "results_scoa.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_results_tool_dry_run_lists_every_training_command(capsys, tmp_path):
    tool = _results_tool()
    tool.main(["--dry-run", "--out", str(tmp_path), "--detector", "m.pt"])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 6 and all(" train " in line for line in lines)
    assert sum("--detector m.pt" in line for line in lines) == 4
    assert sum("--imitation-only" in line for line in lines) == 1
    assert {row.run for row in tool.ROWS} == {line.split("--out ")[1].split()[0].split("/")[-1] for line in lines}


def test_the_results_tool_writes_and_replaces_its_docs_section(tmp_path):
    tool = _results_tool()
    summary = {k: 0.5 for k, _, _ in tool.COLUMNS} | {"closer_share": None}
    results = {row.label: {s: summary for s in tool.SPLITS} for row in tool.ROWS}
    text = tool.table(results, tmp_path, "cpu", None, tmp_path / "nav")
    assert len(text.splitlines()) == 2 + len(tool.ROWS) and "random gate" in text
    docs = tmp_path / "results.md"
    docs.write_text("# Results\n\nother section\n")
    tool.write_docs(docs, "first")
    tool.write_docs(docs, "second")
    page = docs.read_text()
    assert page.count(tool.BEGIN) == 1 and "second" in page and "first" not in page and "other section" in page


def test_the_results_tool_pairs_scoa_with_each_gate_on_the_same_episodes(tmp_path):
    import json

    tool = _results_tool()
    gp = {"scoa": [1.0, 3.0, 2.0], "scoa_oracle": [2.0, 2.0, 2.0]}
    for key in {k for row, others in tool.PAIRED for k in (row, *others)}:
        for split in tool.SPLITS:
            path = tmp_path / "eval" / key / f"{split}.jsonl"
            path.parent.mkdir(parents=True, exist_ok=True)
            values = gp.get(key, [0.5, 2.5, 1.5])  # every gate 0.5 m short of SCoA on each episode
            path.write_text("".join(json.dumps({"goal_progress": v}) + "\n" for v in values + [9.0]))
    lines = tool.paired_table(tmp_path, episodes=3).splitlines()
    assert len(lines) == 2 + sum(len(others) for _, others in tool.PAIRED)
    assert lines[2].startswith("| SCoA (self-Q&A, no oracle) − Never ask |")
    assert lines[2].count("+0.50 [+0.50, +0.50]") == 2  # a constant difference: the episodes' spread cancels
    oracle_never = next(line for line in lines if line.startswith("| SCoA, oracle at test − Never ask"))
    assert "+0.50 [" in oracle_never and "+0.50 [+0.50" not in oracle_never  # (2,2,2) − (0.5,2.5,1.5) varies


def _diagnose_tool():
    spec = importlib.util.spec_from_file_location("diagnose_scoa", ROOT / "tools" / "diagnose_scoa.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def test_the_diagnosis_reports_wata_weta_and_the_answers_effect(trained, capsys):
    out, _ = trained
    tool = _diagnose_tool()
    tool.main([str(out / "straight" / "checkpoint.pt"), "--episodes", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("WaTA (") and "of the candidates are confirmed" in lines[0]
    assert any(line.startswith("  best question") and "Should I go" in line for line in lines)
    weta = next(line for line in lines if line.startswith("WeTA ("))
    assert "AUC against its label" in weta
    own = next(line for line in lines if line.startswith("WaTA (") and "greedy steps" in line)
    assert "the self-answer's AUC against the oracle's answer" in own
    effects = [line for line in lines if line.startswith("goal progress, ")]
    assert len(effects) == 3 and effects[0].startswith("goal progress, no question: ")


def test_the_diagnosis_scores_the_self_answer_against_the_oracles_answer():
    import torch

    def step(alpha_q, confirmed):
        q = torch.tensor([alpha_q])
        return {"alpha_q": q, "alpha_a": q, "valid": torch.ones_like(q, dtype=torch.bool),
                "confirmed": torch.tensor([confirmed])}

    # the best question is confirmed where the question score is sure of it, not where it is not: AUC 1
    steps = [step([0.7, 0.2, 0.1], [True, False, False]), step([0.4, 0.35, 0.25], [False, True, True])]
    shares = _diagnose_tool().confirmed_shares(steps)
    assert shares["steps"] == 2 and shares["question_top_confirmed"] == 0.5
    assert shares["confirmed_share"] == pytest.approx((1 / 3 + 2 / 3) / 2)
    assert shares["self_answer_auc"] == 1.0
    assert _diagnose_tool().confirmed_shares([{"entropy": torch.zeros(1)}]) == {"steps": 0}


def test_the_diagnosis_auc_is_the_chance_a_positive_scores_above_a_negative():
    import numpy as np

    auc = _diagnose_tool().auc
    y = np.array([False, True, False, True])
    assert auc(np.array([0.1, 0.9, 0.2, 0.8]), y) == 1.0
    assert auc(np.array([0.9, 0.1, 0.8, 0.2]), y) == 0.0
    assert auc(np.ones(4), y) == 0.5
    assert auc(np.array([0.3, 0.1, 0.2, 0.3]), y) == 0.375  # of its 4 pairs: 0 + 0 + ½ (a tie) + 1
    assert np.isnan(auc(np.ones(3), np.array([True, True, True])))


def test_the_criterion_is_read_on_its_own_number_of_episodes(tmp_path):
    import json

    tool = _results_tool()
    gp = {"scoa": [1.0, 2.0, 3.0, 4.0], "never": [0.5, 1.5, 2.5, 3.5], "random": [1.0, 2.0, 3.0, 5.0]}
    for key, values in gp.items():
        path = tmp_path / "eval" / key / "valid_unseen.jsonl"
        path.parent.mkdir(parents=True)
        path.write_text("".join(json.dumps({"goal_progress": v, "questions": 2}) + "\n" for v in values))
    text = tool.criterion_text(tmp_path, 3)
    assert text.startswith("The criterion on the first 3 valid_unseen episodes")
    assert "SCoA (self-Q&A, no oracle) 2.00 m at 2.0 questions per episode" in text
    assert "SCoA (self-Q&A, no oracle) − Never ask: +0.50 [+0.50, +0.50]" in text  # the fourth episode is not read
    assert "SCoA (self-Q&A, no oracle) − Random ask (at SCoA's rate): +0.00 [+0.00, +0.00]" in text
