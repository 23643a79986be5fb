"""A simulator compiles each SceneSpec once: a later reset of the same spec starts from a copy of that model, so
nothing an episode changed (a held object's collisions, a toggled lamp's light, a dirtied material) carries over,
and the frames and state are those of a fresh simulator."""

import numpy as np

from moca_sim.expert.planner import interaction_pose
from moca_sim.scene import generate_scene
from moca_sim.sim import simulator as simulator_module
from moca_sim.sim.simulator import SimConfig, Simulator

KITCHEN, BATHROOM = generate_scene("Kitchen", 0), generate_scene("Bathroom", 1)


def _start(sim: Simulator, spec) -> tuple[np.ndarray, np.ndarray, dict]:
    sim.reset(spec, seed=3)
    return sim.step("RotateLeft").rgb, sim.data.qpos.copy(), sim.metadata()["objects"][0]


def test_a_second_reset_of_a_spec_compiles_nothing_and_starts_as_a_fresh_simulator(monkeypatch):
    builds = []
    real = simulator_module.build_scene
    monkeypatch.setattr(simulator_module, "build_scene", lambda *a, **k: builds.append(a[0].scene_id) or real(*a, **k))
    with Simulator(SimConfig(width=64, height=64)) as sim:
        first = _start(sim, KITCHEN)
        mug = next(o for o in sim.built.object_ids if sim.built.type_of(o) == "Mug")
        sim.teleport(interaction_pose(sim, mug))
        assert sim.step("PickupObject", object_id=mug).last_action_success  # changes the model's collisions
        changed = sim.built.model
        _start(sim, BATHROOM)
        again = _start(sim, KITCHEN)
        assert builds == [KITCHEN.scene_id, BATHROOM.scene_id] and sim.built.model is not changed
    with Simulator(SimConfig(width=64, height=64)) as fresh:
        expected = _start(fresh, KITCHEN)
    for a, b, c in zip(first[:2], again[:2], expected[:2], strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, c)
    assert first[2] == again[2] == expected[2]


def test_the_cache_keeps_the_last_scenes_only(monkeypatch):
    monkeypatch.setattr(simulator_module, "BUILD_CACHE", 1)
    with Simulator(SimConfig(width=32, height=32)) as sim:
        sim.reset(KITCHEN)
        sim.reset(BATHROOM)
        assert list(sim._builds) == [BATHROOM.to_json()]


def _state(sim: Simulator) -> np.ndarray:
    import mujoco

    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(sim.built.model, kind))
    mujoco.mj_getState(sim.built.model, sim.data, state, kind)
    return state


def test_a_second_reset_starts_from_the_data_the_first_settled_to_and_the_physics_runs_the_same(monkeypatch):
    import mujoco

    settles = []
    real = simulator_module.settle
    monkeypatch.setattr(simulator_module, "settle", lambda *a, **k: settles.append(1) or real(*a, **k))
    with Simulator(SimConfig(width=32, height=32)) as sim:
        sim.reset(KITCHEN, seed=3)
        first = _state(sim)
        sim.reset(BATHROOM)
        sim.reset(KITCHEN, seed=3)
        again = _state(sim)
        assert len(settles) == 2   # the kitchen settled once
        np.testing.assert_array_equal(again, first)
        np.testing.assert_array_equal(sim.data.xpos, _fresh_after(0)[1])
        mujoco.mj_step(sim.built.model, sim.data, nstep=50)
        np.testing.assert_array_equal(sim.data.qpos, _fresh_after(50)[0])


def _fresh_after(steps: int) -> tuple[np.ndarray, np.ndarray]:
    import mujoco

    with Simulator(SimConfig(width=32, height=32)) as fresh:
        fresh.reset(KITCHEN, seed=3)
        mujoco.mj_step(fresh.built.model, fresh.data, nstep=steps)
        return fresh.data.qpos.copy(), fresh.data.xpos.copy()
