"""Every Python example in README.md and docs/ runs in the suite and does what it shows.

Each ```python block is claimed by exactly one check below (found by a phrase unique to it); a
new example that no check claims fails the suite, so the docs cannot drift from the code.
"""

import shlex
from pathlib import Path

import pytest

from moca_sim.cli import main
from moca_sim.data.generate import GenerationOptions, generate_dataset

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def python_blocks() -> dict[str, list[str]]:
    """The ```python blocks of each document, by file name."""
    return {path.name: [b.split("```", 1)[0] for b in path.read_text().split("```python\n")[1:]] for path in DOCS}


def block(doc: str, phrase: str) -> str:
    found = [b for b in python_blocks()[doc] if phrase in b]
    assert len(found) == 1, f"{doc}: {len(found)} python blocks contain {phrase!r}"
    return found[0]


def run(code: str, where: str, namespace: dict | None = None) -> dict:
    namespace = {} if namespace is None else namespace
    exec(compile(code, where, "exec"), namespace)
    return namespace


#: (document, phrase) of every example; the value says which test runs it.
EXAMPLES = {
    ("README.md", "build_settled(spec)"): "test_readme_scene_and_simulator_examples",
    ("README.md", "fridge = sim.built.instance_index"): "test_readme_scene_and_simulator_examples",
    ("README.md", "sample_episode("): "test_readme_expert_example",
    ("README.md", "EvalSettings(agent"): "test_readme_evaluation_example",
    ("scenes.md", 'generate_scene("Bedroom", seed=4'): "test_scenes_guide_example",
    ("scenes.md", "house = generate_house(1, rooms=4)"): "test_scenes_guide_doors_example",
    ("simulator.md", "SimConfig(width=300, height=300)"): "test_simulator_guide_example",
    ("simulator.md", "gym.make("): "test_gymnasium_example",
    ("simulator.md", "def test_a_drawer_opens_and_closes"): "tests/docs/test_scripted_example.py",
    ("evaluation.md", "class TurnAndGrab"): "tests/eval/test_docs_example.py",
    ("simulator.md", "oracle = Oracle(sim, mug)"): "test_oracle_example",
    ("arm.md", 'interaction_mode="arm"'): "test_arm_guide_example",
    ("navigation.md", 'gym.make("MocaSim/VDN-v0"'): "test_vdn_example",
    ("speaker_counterfactual.md", "restyle(spec, seed=3)"): "tests/scene/test_restyle.py",
}


def test_every_python_example_is_run_by_a_test():
    for doc, blocks in python_blocks().items():
        for code in blocks:
            claims = [phrase for d, phrase in EXAMPLES if d == doc and phrase in code]
            assert len(claims) == 1, f"a python example in {doc} is claimed by {claims or 'no test'}:\n{code}"


def test_the_simulator_guide_shows_the_scripted_test_that_runs():
    example = (ROOT / "tests/docs/test_scripted_example.py").read_text()
    assert example.strip() == block("simulator.md", "def test_a_drawer_opens_and_closes").strip()


def test_readme_scene_and_simulator_examples(capsys):
    ns = run(block("README.md", "build_settled(spec)"), "README.md")
    spec_hash, ngeom, cells = capsys.readouterr().out.split()
    assert spec_hash == ns["spec"].hash() and int(ngeom) > 100 and int(cells) > 50
    run(block("README.md", "fridge = sim.built.instance_index"), "README.md", ns)
    success, target, is_open = capsys.readouterr().out.split()
    assert (success, is_open) == ("True", "True") and target.startswith("Fridge|")


def test_readme_expert_example(capsys):
    run(block("README.md", "sample_episode("), "README.md")
    assert "GoalProgress(satisfied=3, total=3)" in capsys.readouterr().out


def test_readme_evaluation_example(tmp_path, monkeypatch, capsys):
    saved = generate_dataset(
        tmp_path / "data/small", {"valid_unseen": 2}, options=GenerationOptions(width=96, height=96), progress=False
    )
    assert saved["saved"] == 2
    monkeypatch.chdir(tmp_path)
    run(block("README.md", "EvalSettings(agent"), "README.md", {"__name__": "__main__"})
    rate, plw_gc, per_type = capsys.readouterr().out.split(" ", 2)
    assert 0.0 <= float(rate) <= 1.0 and 0.0 <= float(plw_gc) <= 1.0 and per_type.startswith("{")
    assert (tmp_path / "out/eval/mine/episodes.jsonl").read_text().count("\n") == 2


def test_scenes_guide_example():
    ns = run(block("scenes.md", 'generate_scene("Bedroom", seed=4'), "scenes.md")
    assert ns["spec"].room_type == "Bedroom"


def test_scenes_guide_doors_example(capsys):
    run(block("scenes.md", "house = generate_house(1, rooms=4)"), "scenes.md")
    doc = (ROOT / "docs" / "scenes.md").read_text()
    shown = doc.split("house = generate_house(1, rooms=4)", 1)[1].split("```text\n", 1)[1].split("```", 1)[0]
    assert capsys.readouterr().out == shown  # prints what the guide says it prints


def test_simulator_guide_example(capsys):
    run(block("simulator.md", "SimConfig(width=300, height=300)"), "simulator.md")
    moved, opened = capsys.readouterr().out.splitlines()
    assert moved.startswith("True ")
    success, target, is_open = opened.split()
    assert (success, is_open) == ("True", "True") and target.startswith("Fridge|")


def test_gymnasium_example():
    ns = run(block("simulator.md", "gym.make("), "simulator.md")
    ns["env"].close()


def test_arm_guide_example(capsys):
    run(block("arm.md", 'interaction_mode="arm"'), "arm.md")
    picked, costs = capsys.readouterr().out.splitlines()
    success, held = picked.split()
    assert success == "True" and held.startswith("Mug|")
    gap, robot_seconds, ik_ms = map(float, costs.split())
    assert 0.003 < gap < 0.18 and robot_seconds > 1.0 and ik_ms < 20  # the pads stopped on the mug


def test_oracle_example(capsys):
    run(block("simulator.md", "oracle = Oracle(sim, mug)"), "simulator.md")
    count, yes_no, where, looks, which, actions = capsys.readouterr().out.splitlines()
    assert int(count) > 100
    assert yes_no == "Should I go left to the mug? -> No, go ahead."
    assert where == "Where is the mug? -> It is on the counter to your right."
    assert looks == "What does the mug look like? -> It is a blue mug, on the counter."
    assert which == "Which way now? -> Go ahead three steps."
    assert actions == "('MoveAhead', 'MoveAhead', 'MoveAhead')"


def test_vdn_example(capsys):
    run(block("navigation.md", 'gym.make("MocaSim/VDN-v0"'), "navigation.md")
    instruction, asked, walked = capsys.readouterr().out.splitlines()
    assert instruction.split(" ((")[0].endswith(".") and "'Which way now?'" not in instruction.split(" ((")[0]
    question, answer = asked.rsplit(" ", 1)[0].split(" -> ")
    assert question == "Which way now?" and answer.endswith(".") and asked.endswith(" -0.1")
    start, total, success, spl = walked.split()
    assert float(total) == float(start) + 1.0 and (success, spl) == ("True", "1.0")


def readme_command(verb: str) -> list[str]:
    """The README's ``moca-sim <verb>`` command line, as arguments."""
    line = next(ln for ln in (ROOT / "README.md").read_text().splitlines() if f"moca-sim {verb} " in ln)
    return shlex.split(line.split("#", 1)[0])[1:]


@pytest.mark.parametrize("verb", ["rollout"])
def test_readme_command_succeeds(verb, tmp_path, capsys):
    args = readme_command(verb)
    args[args.index("--out") + 1] = str(tmp_path)
    assert main(args) == 0
    assert ", 0 failed" in capsys.readouterr().out
