"""Re-rendered counterfactual houses: the same geometry and poses, another appearance, the same path replays."""

import dataclasses

import numpy as np
import pytest

from moca_sim.catalog.materials import SPLIT_COLOURS, SPLIT_TEXTURES, colour_word, rendered_rgb
from moca_sim.errors import InvalidValueError
from moca_sim.scene import SceneSpec, build_nav_grid, build_scene
from moca_sim.scene.house import generate_house
from moca_sim.scene.restyle import COUNTERFACTUAL_COLOURS, COUNTERFACTUAL_TEXTURES, restyle
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import path_actions, sample_navigation_episode


@pytest.fixture(scope="module")
def house():
    spec = generate_house(1, 2)
    return spec, restyle(spec, 3)


def test_geometry_and_every_pose_are_unchanged(house):
    spec, cf = house
    appearance = {"scene_id", "materials", "lights"}
    for f in dataclasses.fields(SceneSpec):
        if f.name not in appearance:
            assert getattr(cf, f.name) == getattr(spec, f.name), f.name
    assert cf.instances == spec.instances  # ids, classes, positions, yaws, sizes, shape seeds, styles, states
    assert [(lt.pos, lt.dir, lt.directional) for lt in cf.lights] == [(lt.pos, lt.dir, lt.directional)
                                                                      for lt in spec.lights]
    assert set(cf.materials) == set(spec.materials)
    a, b = build_scene(spec), build_scene(cf)
    for field in ("geom_pos", "geom_quat", "geom_size", "geom_type", "body_pos", "body_quat", "jnt_range"):
        np.testing.assert_array_equal(getattr(a.model, field), getattr(b.model, field), err_msg=field)
    assert build_nav_grid(cf).cells == build_nav_grid(spec).cells
    assert SceneSpec.from_json(cf.to_json()) == cf


def test_appearance_changes_from_the_counterfactual_pool_only(house):
    spec, cf = house
    assert all(cf.materials[n] != spec.materials[n] for n in spec.materials)
    assert all(a.diffuse != b.diffuse for a, b in zip(cf.lights, spec.lights))
    unseen_textures = set(SPLIT_TEXTURES["unseen"])
    for m in cf.materials.values():
        if m.texture is not None:
            assert int(m.texture.rsplit("_", 1)[1]) in COUNTERFACTUAL_TEXTURES
            assert int(m.texture.rsplit("_", 1)[1]) not in unseen_textures
    unseen_hues = set(SPLIT_COLOURS["unseen"]) - {"grey", "white"}
    painted = [m for m in cf.materials.values() if m.colour not in ("", "silver", "clear", "wooden")]
    assert painted and not {colour_word(rendered_rgb(m.rgba, m.texture)) for m in painted} & unseen_hues
    assert not set(COUNTERFACTUAL_COLOURS) & set(SPLIT_COLOURS["unseen"])
    assert restyle(spec, 3) == cf and restyle(spec, 4) != cf  # a pure function of (spec, seed)
    with pytest.raises(InvalidValueError, match="restyle seed"):
        restyle(spec, -1)


def test_the_same_path_replays_through_the_same_poses_with_other_frames(house):
    spec, cf = house
    grid = build_nav_grid(spec)
    episode = sample_navigation_episode(spec, 5, "navigate_to_region", grid)
    actions = path_actions(episode.path, episode.start_rotation)
    walks = []
    for scene in (spec, cf):
        with Simulator(SimConfig(width=48, height=48)) as sim:
            sim.reset(scene, episode.start)
            poses, frames = [sim.pose], [sim.rgb().copy()]
            for action in actions:
                assert sim.step(action).last_action_success
                poses.append(sim.pose)
                frames.append(sim.rgb().copy())
        walks.append((poses, frames))
    (poses, frames), (cf_poses, cf_frames) = walks
    assert poses == cf_poses and poses[-1].cell in episode.goal_cells
    differences = [np.abs(f.astype(int) - g.astype(int)).mean() for f, g in zip(frames, cf_frames)]
    assert min(differences) > 2.0


def test_the_guide_example_prints_what_it_shows(capsys):
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "speaker_counterfactual.md").read_text()
    code = next(b.split("```", 1)[0] for b in doc.split("```python\n")[1:] if "restyle(spec, seed=3)" in b)
    exec(compile(code, "speaker_counterfactual.md", "exec"), {})
    shown = doc.split("prints\n\n```text\n", 1)[1].split("```", 1)[0]
    assert capsys.readouterr().out == shown
