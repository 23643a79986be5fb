"""MocaSim/VDN-v0 in houses: HouseScenes draws houses of N rooms from the split's seeds; region goals are the
house's rooms, the route instruction names the goal room, and the shortest path reaches it."""

import numpy as np
import pytest

from moca_sim.envs.vdn import HouseScenes, ShortestPathPolicy, VdnEnv
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.language.templates import display_name
from moca_sim.tasks.navigation import cell_point, room_at


def test_house_scenes_draw_houses_of_the_splits_seeds():
    scenes = HouseScenes(4, "valid_unseen")
    ids = {scenes(np.random.default_rng(k)).scene_id for k in range(6)}
    assert ids <= {f"House4_{s}_unseen" for s in range(1000, 1004)} and len(ids) > 1
    assert HouseScenes(3, seeds=(5, 6))(np.random.default_rng(0)).scene_id == "House3_5_seen"
    with pytest.raises(InvalidValueError, match="2 to 8 rooms"):
        HouseScenes(50)
    with pytest.raises(UnknownNameError, match="valid_unseen"):
        HouseScenes(4, "validation")
    with pytest.raises(InvalidValueError, match="start, stop"):
        HouseScenes(4, seeds=(3, 3))


def test_region_episodes_in_a_real_house_reach_the_room_the_instruction_names():
    with VdnEnv(scenes=HouseScenes(4, "valid_unseen", seeds=(1000, 1001)), task_type="navigate_to_region",
                instruction_style="route", width=32, height=32) as env:
        for k in range(2):
            obs, info = env.reset(seed=0, options={"episode_index": k})
            spec, e = env.sim.spec, env.episode
            assert info["scene_id"] == "House4_1000_unseen" and len(spec.rooms) == 4
            assert e.goal_room in {r.room_type for r in spec.rooms}
            assert room_at(spec, cell_point(e.start_cell, e.grid_step)) != e.goal_room
            assert display_name(e.goal_room) in info["instruction"].lower()
            policy = ShortestPathPolicy(env)
            policy.reset(info)
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy(obs, info))
                done = terminated or truncated
            assert terminated and info["metrics"]["success"] and info["metrics"]["spl"] == 1.0
