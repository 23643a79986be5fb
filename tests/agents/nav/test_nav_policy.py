"""The shared navigation policy: shapes, the three variants, and that its two forms agree."""

import numpy as np
import pytest
import torch

from agents.nav.config import TINY_POLICY
from agents.nav.policy import History, NavPolicy, NavPolicyConfig, as_tensors
from moca_sim.errors import UnknownNameError

A, V, L, D, HW = 13, 50, 7, 9, 40


def config(modality="both", window=4):
    return NavPolicyConfig(n_actions=A, vocab_size=V, modality=modality, word_dim=8, hidden=16, channels=(4, 8, 8),
                           frame_dim=16, action_dim=4, window=window)


def sequence(b=2, t=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"rgb": torch.randint(0, 256, (b, t, HW, HW, 3), generator=g, dtype=torch.uint8),
            "prev_action": torch.randint(0, A, (b, t), generator=g),
            "instruction": torch.randint(1, V, (b, L), generator=g),
            "dialog": torch.randint(0, V, (b, t, D), generator=g),
            "valid": torch.ones(b, t)}


def unroll(policy, s):
    return policy.unroll(s["rgb"], s["prev_action"], s["instruction"], s["dialog"], s["valid"])


@pytest.mark.parametrize("modality", ["both", "vision", "language"])
def test_the_policy_gives_logits_and_values_per_step(modality, one_thread):
    torch.manual_seed(0)
    policy = NavPolicy(config(modality))
    logits, values, (h, c) = unroll(policy, sequence())
    assert logits.shape == (2, 5, A) and values.shape == (2, 5) and h.shape == c.shape == (2, 16)
    assert torch.isfinite(logits).all() and torch.isfinite(values).all()


def test_each_variant_reads_only_its_inputs(one_thread):
    torch.manual_seed(0)
    s = sequence()
    other_tokens = s | {"instruction": torch.randint(1, V, (2, L)), "dialog": torch.randint(1, V, (2, 5, D))}
    other_frames = s | {"rgb": torch.randint(0, 256, s["rgb"].shape, dtype=torch.uint8)}
    for modality, reads_tokens, reads_frames in (("both", True, True), ("vision", False, True),
                                                 ("language", True, False)):
        policy = NavPolicy(config(modality)).eval()
        base = unroll(policy, s)[0]
        tokens_matter = not torch.allclose(base, unroll(policy, other_tokens)[0])
        frames_matter = not torch.allclose(base, unroll(policy, other_frames)[0])
        assert (tokens_matter, frames_matter) == (reads_tokens, reads_frames), modality


def test_invalid_steps_keep_the_state():
    torch.manual_seed(0)
    policy = NavPolicy(config()).eval()
    s = sequence(b=1, t=4)
    padded = s | {"valid": torch.tensor([[1.0, 1.0, 0.0, 0.0]])}
    _, _, state_short = policy.unroll(*(s[k][:, :2] for k in ("rgb", "prev_action")), s["instruction"],
                                      s["dialog"][:, :2], s["valid"][:, :2])
    _, _, state_padded = unroll(policy, padded)
    assert torch.allclose(state_short[0], state_padded[0]) and torch.allclose(state_short[1], state_padded[1])


def test_the_window_form_equals_the_recurrent_form_within_the_window(one_thread):
    """While an episode is shorter than the window, the feed-forward form (RL) is the recurrent one (IL)."""
    torch.manual_seed(0)
    policy = NavPolicy(config(window=4)).eval()
    rng = np.random.default_rng(0)
    history = History(4, A)
    instruction = rng.integers(1, V, L)
    obs = [{"rgb": rng.integers(0, 256, (HW, HW, 3), dtype=np.uint8), "instruction": instruction,
            "dialog": rng.integers(0, V, D)} for _ in range(3)]  # a question asked at each step
    actions = [3, 0]
    windows = [history.reset(obs[0])] + [history.push(a, o) for a, o in zip(actions, obs[1:])]
    assert windows[0]["valid"].tolist() == [0, 0, 0, 1] and windows[0]["prev_action"][-1] == A
    assert windows[0]["prev_action"][0] == A + 1 and windows[-1]["prev_action"][-2:].tolist() == actions
    seq = {"rgb": torch.as_tensor(np.stack([o["rgb"] for o in obs]))[None],
           "prev_action": torch.tensor([[A, *actions]]), "instruction": torch.as_tensor(instruction)[None],
           "dialog": torch.as_tensor(np.stack([o["dialog"] for o in obs]))[None], "valid": torch.ones(1, 3)}
    with torch.no_grad():
        recurrent = unroll(policy, seq)[0][0]
        for t, window in enumerate(windows):  # the dialog enters the output only, not the state: the latest suffices
            assert torch.allclose(policy.window_logits(as_tensors(window))[0], recurrent[t], atol=1e-5)


def test_a_config_names_its_errors():
    with pytest.raises(UnknownNameError, match="modality 'audio'"):
        NavPolicyConfig(modality="audio")
    with pytest.raises(ValueError, match="hidden must be an integer >= 1"):
        NavPolicyConfig(hidden=0)
    assert TINY_POLICY.window >= 1
