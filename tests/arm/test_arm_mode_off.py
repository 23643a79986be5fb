"""Arm mode is opt-in: the default simulator is abstract mode, built and behaving exactly as before."""

import pytest

from moca_sim.errors import UnknownNameError
from moca_sim.scene import build_scene, generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator, _add_agent_body


def test_the_default_is_abstract_mode_and_a_bad_mode_names_the_choices():
    assert SimConfig().interaction_mode == "abstract"
    with pytest.raises(UnknownNameError, match="arm"):
        SimConfig(interaction_mode="robot")


def test_abstract_mode_builds_the_same_model_as_without_arm_mode_and_has_no_robot():
    spec = generate_scene("Bathroom", 2)
    with Simulator(SimConfig(width=32, height=32)) as sim:
        sim.reset(spec, seed=1)
        assert sim.robot is None
        model = sim.built.model
        assert not any(model.body(b).name.startswith("robot/") for b in range(model.nbody))
        plain = build_scene(spec, extend=_add_agent_body).model
        assert (model.nbody, model.ngeom, model.nq, model.nu) == (plain.nbody, plain.ngeom, plain.nq, plain.nu)
        thing = next(o for o in sim.built.free_qpos if sim.step("PickupObject", object_id=o).last_action_success)
        assert sim.held == thing
        assert (sim.built.model.geom_contype[sim.built.geom_instance == sim.built.instance_index(thing)] == 0).all()
