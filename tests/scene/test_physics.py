"""Built scenes are physically valid: settled, nothing penetrating, drifting, lost or blocked.

A smaller version of ``tools/bench_scenes.py`` (which runs 40 seeds of each room type and split).
"""

import pytest

from moca_sim.catalog import ROOM_TYPES
from moca_sim.scene import build_settled, generate_scene
from moca_sim.scene.validate import validate


@pytest.mark.parametrize("split", ["seen", "unseen"])
@pytest.mark.parametrize("room_type", ROOM_TYPES)
@pytest.mark.parametrize("seed", [0, 1])
def test_scene_is_physically_valid(room_type, seed, split):
    built, data, report = build_settled(generate_scene(room_type, seed, split))
    assert report.at_rest, report
    result = validate(built, data)
    assert not result.penetrating, result.penetrating
    assert not result.below_floor and not result.outside
    assert not result.drifting, result.drifting
    assert not result.blocked_joints, result.blocked_joints


def test_every_articulation_is_mapped_to_its_fixture():
    spec = generate_scene("Kitchen", 4)
    built, _, _ = build_settled(spec)
    owners = {j.object_id for j in built.joints}
    openable = {i.object_id for i in spec.instances if i.object_type in ("Fridge", "Cabinet", "Drawer", "Microwave")}
    assert openable <= owners
    for j in built.joints:
        assert built.model.jnt_limited[j.joint_id]


def test_geoms_map_to_instances():
    spec = generate_scene("Bedroom", 2)
    built, _, _ = build_settled(spec)
    mapped = set(built.geom_instance[built.geom_instance >= 0].tolist())
    assert mapped == set(range(len(spec.instances)))
    assert (built.geom_instance == -1).sum() >= 5  # floor, ceiling and walls
