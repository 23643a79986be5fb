"""Reference checkpoints: exported in float16 with their sha256 and command, loadable as ``reference``."""

import hashlib
import json
from dataclasses import replace

import pytest
import torch

from agents import reference
from agents.imitation.train import CPU, load_policy, train_policy
from agents.maskgen.train import load_maskgen
from agents.runs import read_checkpoint
from moca_sim.cli import main
from moca_sim.errors import InvalidValueError
from moca_sim.eval.runner import EvalSettings, evaluate


@pytest.fixture(scope="module")
def trained(tiny_data, tiny_maskgen, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference_run")
    train_policy("moca", tiny_data, tiny_maskgen, out, replace(CPU, batch_size=2, max_steps=1), progress=False)
    return out / "checkpoint.pt"


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setattr(reference, "FOLDER", tmp_path / "reference")
    return tmp_path / "reference"


def test_export_halves_the_weights_and_records_hash_and_command(trained, tiny_maskgen, folder):
    path = reference.export_reference(trained, "moca-sim train moca --data d", folder)
    reference.export_reference(tiny_maskgen, "moca-sim train maskgen --data d", folder)
    assert path == folder / "moca.pt" and path.stat().st_size < 0.6 * trained.stat().st_size
    ckpt = torch.load(path, weights_only=True)
    assert "optimizer" not in ckpt and "optimizer" not in ckpt["maskgen"]
    floats = [t for t in (*ckpt["model"].values(), *ckpt["maskgen"]["model"].values()) if t.is_floating_point()]
    assert floats and all(t.dtype == torch.float16 for t in floats)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert set(manifest) == {"moca.pt", "maskgen.pt"}
    assert manifest["moca.pt"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert manifest["moca.pt"]["command"] == "moca-sim train moca --data d"


def test_reference_loads_by_name_and_acts_like_the_run(trained, tiny_maskgen, folder):
    reference.export_reference(trained, "cmd", folder)
    reference.export_reference(tiny_maskgen, "cmd", folder)
    assert read_checkpoint("reference", "moca")["kind"] == "moca"
    original, half = load_policy(trained, ("moca",)), load_policy("reference", ("moca",))
    for name, p in original.model.state_dict().items():
        q = half.model.state_dict()[name]
        assert q.dtype == p.dtype and torch.allclose(p.float(), q.float(), rtol=2e-3, atol=2e-3), name
    frames = torch.randint(0, 256, (1, 3, 64, 64), dtype=torch.uint8)
    a, b = load_maskgen(tiny_maskgen), load_maskgen("reference")
    with torch.no_grad():
        assert torch.allclose(a(frames)[0], b(frames)[0], atol=0.05)


def test_reference_names_what_is_missing_or_ambiguous(trained, folder):
    reference.export_reference(trained, "cmd", folder)
    with pytest.raises(InvalidValueError, match="no reference checkpoint of kind 'seq2seq'.*there are: moca"):
        read_checkpoint("reference", "seq2seq")
    with pytest.raises(InvalidValueError, match="moca or seq2seq; choose an agent of one kind"):
        read_checkpoint("reference", ("moca", "seq2seq"))


def test_eval_with_the_reference_checkpoint(trained, tiny_data, folder, tmp_path, monkeypatch):
    reference.export_reference(trained, "cmd", folder)
    settings = EvalSettings("moca", str(tiny_data), "valid_seen", checkpoint="reference", max_steps=5)
    assert evaluate(settings, tmp_path / "eval", progress=False)["episodes"] == 1
    # and from the command line, in another directory than the package's (the name is not a path)
    monkeypatch.chdir(tmp_path)
    assert main(["eval", "--agent", "moca", "--checkpoint", "reference", "--data", str(tiny_data), "--split",
                 "valid_seen", "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    assert json.loads((tmp_path / "cli" / "summary.json").read_text())["checkpoint"] == "reference"


def test_the_committed_references_match_their_manifest_and_load():
    """agents/reference/ as committed (tools/export_reference.py after tools/results.py): each file is the one
    its manifest hashes, and each loads by the name ``reference`` as its kind."""
    manifest = json.loads((reference.FOLDER / "manifest.json").read_text())
    assert set(manifest) == {"maskgen.pt", "moca.pt", "seq2seq.pt"}
    for name, entry in manifest.items():
        data = (reference.FOLDER / name).read_bytes()
        assert len(data) == entry["bytes"] and hashlib.sha256(data).hexdigest() == entry["sha256"], name
        assert entry["command"].startswith(f"moca-sim train {entry['kind']} ")
    assert load_maskgen("reference").training is False
    assert load_policy("reference", ("moca",)).kind == "moca"
    assert load_policy("reference", ("seq2seq",)).kind == "seq2seq"
