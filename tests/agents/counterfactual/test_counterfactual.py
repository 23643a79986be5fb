"""Counterfactual training (seed 003): the interpolation and its prior, the minimal intervention on a toy policy,
the factual + counterfactual objective in nav-il (interp and rerender, IL and IL+RL), and the one-house error."""

import csv
from dataclasses import replace

import numpy as np
import pytest
import torch

from agents import runs
from agents.counterfactual.interpolation import PAPER, align, draw_prior, interpolate, minimal_intervention
from agents.counterfactual.objective import training_scenes
from agents.nav.il import TINY, train_il
from moca_sim.errors import InvalidValueError


def test_the_prior_is_beta_075_075_and_seeded():
    u = draw_prior((200_000,), np.random.default_rng(0))
    assert u.min() >= 0 and u.max() <= 1
    a = b = 0.75
    assert abs(float(u.mean()) - a / (a + b)) < 0.005
    assert abs(float(u.var()) - a * b / ((a + b) ** 2 * (a + b + 1))) < 0.003  # 0.1

    from scipy.stats import beta

    for x in (0.05, 0.1, 0.5, 0.9):  # its distribution function is Beta(0.75, 0.75)'s (U-shaped, not uniform)
        assert abs(float((u < x).float().mean()) - beta.cdf(x, a, b)) < 0.005
    assert torch.equal(draw_prior((5, 3), np.random.default_rng(4)), draw_prior((5, 3), np.random.default_rng(4)))


def test_the_interpolation_mixes_element_wise_and_aligns_a_shorter_partner():
    z, zp = torch.ones(1, 3, 2), torch.zeros(1, 3, 2)
    u = torch.tensor([[1.0, 0.25]])
    out = interpolate(z, zp, u)
    assert torch.allclose(out, torch.tensor([[[1.0, 0.25]] * 3]))
    assert torch.equal(interpolate(z, zp, torch.ones(1, 2)), z)
    assert torch.equal(interpolate(z, zp, torch.zeros(1, 2)), zp)
    short = torch.arange(6.0).reshape(1, 3, 2)
    aligned = align(short, torch.tensor([[1.0, 1.0, 0.0]]), 4)  # two valid steps: the second repeated
    assert aligned.tolist() == [[[0, 1], [2, 3], [2, 3], [2, 3]]]


def test_the_minimal_intervention_flips_the_action_of_a_toy_policy():
    torch.manual_seed(0)
    d = 8
    weight = torch.zeros(2, d)
    weight[0, 0], weight[1, 1] = 30.0, 30.0  # action 0 follows feature 0, action 1 feature 1; the rest is ignored
    logits_of = lambda z: z @ weight.T  # noqa: E731
    z = torch.zeros(1, 4, d)
    z[..., 0] = 1.0  # factual: action 0
    zp = torch.zeros(1, 4, d)
    zp[..., 1] = 1.0  # the other environment: action 1
    actions, valid = torch.zeros(1, 4, dtype=torch.long), torch.ones(1, 4)
    u0 = torch.full((1, d), 0.52)  # a draw near the boundary: the policy is not saturated there
    assert logits_of(interpolate(z, zp, u0)).argmax(-1).eq(0).all()  # the prior's draw does not flip it
    u = minimal_intervention(logits_of, z, zp, actions, valid, u0, PAPER)
    assert logits_of(interpolate(z, zp, u)).argmax(-1).eq(1).all()  # the intervention does
    assert (u >= 0).all() and (u <= 1).all()
    assert (u[0, 2:] > u0[0, 2:]).all()  # the features the policy ignores are edited less (u towards 1)
    assert u[0, 0] < u0[0, 0] and u[0, 1] < u0[0, 1]
    assert torch.equal(minimal_intervention(logits_of, z, zp, actions, valid, u0, PAPER), u)


def test_interpolation_with_one_training_house_is_an_error_naming_the_count(tmp_path):
    one = replace(TINY, env=replace(TINY.env, scene_seeds=(0, 1)), counterfactual="interp")  # one floor plan
    assert training_scenes(one.env, None) == 1
    with pytest.raises(InvalidValueError, match=r"at least 2 training scenes.*has 1"):
        train_il(tmp_path / "run", one, progress=False)
    assert not (tmp_path / "run").exists()


def _rows(out):
    with (out / runs.LOG).open() as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("mode, rl", [("interp", 0.0), ("rerender", 1.0)])
def test_nav_il_trains_with_the_counterfactual_objective_and_resumes(tmp_path, mode, rl):
    torch.set_num_threads(1)
    env = replace(TINY.env, max_steps=12)
    config = replace(TINY, env=env, steps=3, batch_episodes=2, valid_split=None, save_every=1, counterfactual=mode,
                     rl_weight=rl or None)
    out = tmp_path / mode
    metrics = train_il(out, replace(config, max_steps=2), progress=False)
    rows = _rows(out)
    assert metrics["step"] == 2 and metrics["counterfactual"] == mode
    assert all(float(r["cf_loss"]) > 0 for r in rows)
    assert all(r["rl_loss"] != "" for r in rows) == bool(rl)
    resumed = train_il(out, config, progress=False)
    assert resumed["step"] == 3 and len(_rows(out)) == 3
