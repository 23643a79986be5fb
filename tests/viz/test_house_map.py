"""The top-down house map names every room and shows its furniture; ``moca-sim scene --house`` writes it."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from moca_sim.cli import main
from moca_sim.scene import SceneSpec, build_settled
from moca_sim.scene.house import generate_house
from moca_sim.sim.render import SceneRenderer
from moca_sim.viz.scene_pictures import house_map, world_to_topdown

SIZE = 320


@pytest.fixture(scope="module")
def maps():
    spec = generate_house(1, 4)
    built, data, _ = build_settled(spec)
    with SceneRenderer(built, SIZE, SIZE) as renderer:
        labelled, plain = house_map(renderer, data), house_map(renderer, data, labels=False)
        instances = renderer.top_down_instances(data)
    empty = dataclasses.replace(spec, fixtures=(), objects=())
    built_empty, data_empty, _ = build_settled(empty)
    with SceneRenderer(built_empty, SIZE, SIZE) as renderer:
        bare = house_map(renderer, data_empty, labels=False)
    return spec, built, labelled.astype(np.int16), plain.astype(np.int16), bare.astype(np.int16), instances


def _room_box(built, room):
    xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
    c0, r0 = world_to_topdown(built, SIZE, min(xs), max(ys))
    c1, r1 = world_to_topdown(built, SIZE, max(xs), min(ys))
    return slice(r0, r1), slice(c0, c1)


def test_every_room_is_named_at_its_centre(maps):
    spec, built, labelled, plain, _, _ = maps
    text = np.abs(labelled - plain).max(axis=2) > 60
    for room in spec.rooms:
        xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
        col, row = world_to_topdown(built, SIZE, (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)
        near = text[row - 8:row + 8, col - 40:col + 40]
        assert near.sum() > 20, room.name  # letters drawn there
        ink = labelled[row - 8:row + 8, col - 40:col + 40][near]
        assert (ink.min(axis=1) > 200).sum() > 5 and (ink.max(axis=1) < 60).sum() > 5  # white on a dark outline
    assert text.mean() < 0.05  # and nowhere much else


def test_the_map_shows_each_rooms_furniture(maps):
    spec, built, _, plain, bare, instances = maps
    changed = np.abs(plain - bare).max(axis=2) > 30
    for room in spec.rooms:
        if room.room_type == "Hallway":
            continue
        rows, cols = _room_box(built, room)
        ids = instances[rows, cols]
        assert (ids >= 0).mean() > 0.1, room.name  # furniture covers part of the room ...
        assert changed[rows, cols][ids >= 0].mean() > 0.8, room.name  # ... and the map shows it there


def test_scene_verb_writes_a_house(tmp_path):
    out = tmp_path / "house"
    args = ["scene", "--house", "--rooms", "3", "--seed", "1", "--out", str(out), "--size", "64", "--views", "1"]
    assert main(args) == 0
    assert {"scene.json", "topdown.png", "ego_0.png", "summary.json"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene_id"] == "House3_1_seen" and len(summary["rooms"]) == 3
    spec = SceneSpec.read(out / "scene.json")
    assert spec.hash() == summary["hash"] == generate_house(1, 3).hash()


@pytest.mark.parametrize("rooms", ["0", "50"])
def test_scene_verb_names_the_valid_room_counts(rooms, tmp_path):
    result = subprocess.run([sys.executable, "-m", "moca_sim.cli", "scene", "--house", "--rooms", rooms, "--seed", "1",
                             "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert result.returncode == 2
    assert f"a house has 2 to 8 rooms (its hallway included), got {rooms}" in result.stderr
    assert not (tmp_path / "x").exists()
