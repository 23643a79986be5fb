"""SCoA's equations one module at a time (no simulator): WeTA (eqs. 1–3), WaTA (eqs. 4–6), the state update and
action head (eqs. 7–8), the candidates, the gates, A2C's returns and loss (eq. 11), and bad input."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from agents.scoa.baselines import Gate
from agents.scoa.candidates import Candidate, DetectorViews, candidates, detected_questions, encode_texts, side_of
from agents.scoa.config import TINY, ScoaConfig
from agents.scoa.episode import EpisodeMode
from agents.scoa.policy import ScoaPolicy, ScoaPolicyConfig
from agents.scoa.train import a2c_loss, returns, value_scale
from agents.scoa.wata import WaTA, best_question, confirm_loss, masked_softmax, wata_kl
from agents.scoa.weta import ASK, NO_ASK, WeTA, gumbel_softmax, normalised_entropy, pseudo_label, weta_loss
from moca_sim.dialog.questions import Question
from moca_sim.envs.vdn import navigation_vocab
from moca_sim.errors import InvalidValueError, UnknownNameError

CONFIG = ScoaPolicyConfig(vocab_size=50, word_dim=8, hidden=16, frame_dim=12, question_dim=10, feature_channels=4,
                          action_dim=4, candidates=5, yes_ids=(7, 3), no_ids=(8, 3))


# --- WeTA --------------------------------------------------------------------------------------
def test_gumbel_softmax_is_one_hot_forward_with_the_soft_samples_gradient():
    logits = torch.tensor([[0.3, -0.2], [1.0, 2.0]], requires_grad=True)
    hard = gumbel_softmax(logits, 0.5, torch.Generator().manual_seed(3))
    assert hard.shape == (2, 2) and set(hard.detach().flatten().tolist()) <= {0.0, 1.0}
    assert torch.equal(hard.detach().sum(-1), torch.ones(2))
    weights = torch.tensor([[1.0, -2.0], [0.5, 3.0]])
    (hard * weights).sum().backward()
    straight = logits.grad.clone()
    logits.grad = None
    soft = gumbel_softmax(logits, 0.5, torch.Generator().manual_seed(3), hard=False)
    (soft * weights).sum().backward()
    assert torch.allclose(straight, logits.grad) and straight.abs().sum() > 0
    # the same generator seed, the same sample; no generator: the argmax
    again = gumbel_softmax(logits, 0.5, torch.Generator().manual_seed(3))
    assert torch.equal(again.detach(), hard.detach())
    assert gumbel_softmax(logits, 1.0, None).detach().argmax(-1).tolist() == [0, 1]
    with pytest.raises(InvalidValueError, match="temperature must be > 0"):
        gumbel_softmax(logits, 0.0, None)


def test_the_entropy_pseudo_label_asks_when_the_action_distribution_is_near_uniform():
    uniform = torch.full((1, 6), 1 / 6)
    sure = torch.tensor([[0.95, 0.01, 0.01, 0.01, 0.01, 0.01]])
    assert float(normalised_entropy(uniform)) == pytest.approx(1.0)
    assert float(normalised_entropy(torch.tensor([[1.0, 0, 0, 0, 0, 0]]))) == pytest.approx(0.0, abs=1e-6)
    labels = pseudo_label(normalised_entropy(torch.cat([uniform, sure])), 0.5)
    assert labels.tolist() == [ASK, NO_ASK]
    h = normalised_entropy(sure)
    assert pseudo_label(h, float(h) - 1e-3).tolist() == [ASK] and pseudo_label(h, float(h) + 1e-3).tolist() == [NO_ASK]
    with pytest.raises(InvalidValueError, match=r"epsilon must be in \[0, 1\], got 1.5"):
        pseudo_label(h, 1.5)


def test_the_relative_label_asks_at_the_most_uncertain_share_of_the_episode():
    from agents.scoa.weta import relative_label

    entropies = torch.tensor([0.60, 0.70, 0.65, 0.70, 0.61])
    assert relative_label(entropies, 0.4).tolist() == [NO_ASK, ASK, NO_ASK, ASK, NO_ASK]
    assert relative_label(entropies, 0.2).tolist() == [NO_ASK, ASK, NO_ASK, NO_ASK, NO_ASK]  # the earlier of equals
    assert relative_label(entropies, 0.0).tolist() == [NO_ASK] * 5
    assert relative_label(entropies, 1.0).tolist() == [ASK] * 5
    assert relative_label(entropies - 0.5, 0.4).tolist() == relative_label(entropies, 0.4).tolist()  # scale-free
    with pytest.raises(InvalidValueError, match=r"asking share must be a number in \[0, 1\], got 1.5"):
        relative_label(entropies, 1.5)
    with pytest.raises(InvalidValueError, match=r"ask_share must be a number in \[0.0, 1.0\], got -0.1"):
        ScoaConfig(ask_share=-0.1)


def test_the_weta_loss_is_the_gates_cross_entropy_against_the_labels():
    gate = WeTA(16)
    logits = gate(torch.randn(3, 16)).detach()
    assert logits.shape == (3, 2)
    labels = torch.tensor([0, 1, 1])
    assert float(weta_loss(logits, labels)) == pytest.approx(float(F.cross_entropy(logits, labels)))


# --- WaTA --------------------------------------------------------------------------------------
def test_question_and_answer_scores_are_distributions_over_the_valid_candidates():
    torch.manual_seed(0)
    wata = WaTA(8, 12, 10, 6)
    d, target, x = torch.randn(2, 5, 10), torch.randn(2, 8), torch.randn(2, 6, 12)
    valid = torch.tensor([[True, True, True, False, False], [True] * 5])
    aq = wata.question_scores(d, valid, target, x)
    x_opt, action = torch.randn(2, 6, 12), torch.tensor([2, 4])
    aa = wata.answer_scores(d, valid, x_opt, action)
    for scores in (aq, aa):
        assert scores.shape == (2, 5)
        assert torch.allclose(scores.sum(-1), torch.ones(2))
        assert torch.all(scores[0, 3:] == 0)
    # eq. 4 by hand: softmax(softmax(language) + softmax(vision)) over the valid slots
    language = (d[1] @ wata.w_l(target[1])).softmax(-1)
    vision = (d[1] @ wata.w_v(x[1]).sum(0)).softmax(-1)
    assert torch.allclose(aq[1], (language + vision).softmax(-1), atol=1e-6)
    # eq. 5 by hand, with the oracle's next optimal action beside its view; another action scores otherwise
    key = wata.w_a(x_opt[1]).sum(0) + wata.optimal_action.weight[4]
    assert torch.allclose(aa[1], (d[1] @ key).softmax(-1), atol=1e-6)
    assert not torch.allclose(aa, wata.answer_scores(d, valid, x_opt, torch.tensor([3, 0])))
    assert best_question(aq).shape == (2,) and int(best_question(aq)[0]) < 3
    with pytest.raises(InvalidValueError, match="at least one valid"):
        masked_softmax(torch.zeros(1, 3), torch.zeros(1, 3, dtype=torch.bool))


def test_the_wata_kl_is_kl_of_question_from_answer_scores_and_distils_into_the_question_score_only():
    valid = torch.tensor([[True, True, True, False]])
    aq = torch.tensor([[0.5, 0.3, 0.2, 0.0]], requires_grad=True)
    aa = torch.tensor([[0.2, 0.2, 0.6, 0.0]], requires_grad=True)
    kl = wata_kl(aq, aa, valid)
    expected = sum(p * math.log(p / q) for p, q in ((0.5, 0.2), (0.3, 0.2), (0.2, 0.6)))
    assert kl.item() == pytest.approx(expected, rel=1e-5)
    kl.backward()
    assert aa.grad is None or torch.all(aa.grad == 0)
    assert aq.grad.abs().sum() > 0
    assert float(wata_kl(aa.detach(), aa.detach(), valid)) == pytest.approx(0.0, abs=1e-6)


def test_the_answer_score_target_is_the_oracles_confirmed_candidates():
    aa = torch.tensor([[0.5, 0.25, 0.25], [0.2, 0.3, 0.5]])
    valid = torch.ones(2, 3, dtype=torch.bool)
    confirmed = torch.tensor([[True, False, True], [False, False, False]])
    assert float(confirm_loss(aa, confirmed, valid)) == pytest.approx(-(math.log(0.5) + math.log(0.25)) / 2)
    assert confirm_loss(aa, torch.zeros(2, 3, dtype=torch.bool), valid) is None


# --- the state update and the action head ----------------------------------------------------------
def test_the_policy_step_shapes_and_the_question_update():
    torch.manual_seed(0)
    policy = ScoaPolicy(CONFIG)
    instruction = torch.tensor([[5, 6, 0, 0]])
    t = policy.target(instruction)
    assert torch.allclose(t, policy.embed(torch.tensor([5, 6])).mean(0, keepdim=True))
    h, c = policy.initial_state(t)
    assert h.shape == (1, 16) and torch.all(c == 0)
    x = policy.patches(torch.rand(1, 6, 4))  # six patches of the detector's 4-channel features
    assert x.shape == (1, 6, 12)
    with pytest.raises(InvalidValueError, match=r"view features must be \(B, 6, 4\), got \(1, 6, 5\)"):
        policy.patches(torch.rand(1, 6, 5))
    # where a thing is survives eqs. 4–5's sum over the patches: the same two patches, swapped, sum otherwise
    with torch.no_grad():
        policy.position.normal_()
    f = torch.zeros(1, 6, 4)
    f[0, 0], f[0, 2] = torch.tensor([3.0, 0, 0, 0]), torch.tensor([0, 0, 0, -3.0])
    assert not torch.allclose(policy.patches(f).sum(1), policy.patches(f[:, [2, 1, 0, 3, 4, 5]]).sum(1))
    d = policy.questions(torch.randint(1, 50, (1, 5, 7)))
    assert d.shape == (1, 5, 10)
    s = policy.self_answer(torch.tensor([0.2]), 5)  # the uniform score over 5: p = 1/2
    ends = policy.text(policy.answer_ends)
    assert torch.allclose(s, (ends[0] + ends[1]) / 2, atol=1e-6)
    # the oracle's yes and no are the two ends the self-answer mixes
    assert torch.allclose(policy.answer_embedding(torch.tensor([1.0, 0.0])), ends, atol=1e-6)
    assert torch.allclose(policy.self_answer(torch.tensor([1.0]), 4), policy.answer_embedding(torch.tensor([0.8])))
    # eq. 7: no question leaves the state; a question moves it by [d; s] W^d
    assert torch.equal(policy.ask_with(h, torch.zeros(1), d[:, 0], s), h)
    moved = policy.ask_with(h, torch.ones(1), d[:, 0], s)
    assert torch.allclose(moved - h, policy.w_d(torch.cat([d[:, 0], s], -1)))
    logits, value, (h2, c2) = policy.advance((moved, c), x, torch.tensor([policy.start]))
    assert logits.shape == (1, 6) and value.shape == (1,) and h2.shape == (1, 16)
    # the gate's straight-through sample carries the navigation loss's gradient back to WeTA
    ask = gumbel_softmax(policy.weta(h), 1.0, torch.Generator().manual_seed(1))[:, ASK]
    logits, _, _ = policy.advance((policy.ask_with(h, ask, d[:, 0], s), c), x, torch.tensor([policy.start]))
    F.cross_entropy(logits, torch.tensor([2])).backward()
    assert policy.weta.mlp[0].weight.grad.abs().sum() > 0


def test_a_policy_without_its_self_answer_words_is_refused():
    with pytest.raises(InvalidValueError, match="yes_ids, no_ids"):
        ScoaPolicy(ScoaPolicyConfig(vocab_size=10))


# --- candidates ----------------------------------------------------------------------------------------
def test_candidates_put_the_targets_four_first_and_ask_each_class_and_side_once():
    seen = [(Question("yes_no", "Mug", "left"), 0.9), (Question("yes_no", "Apple", "ahead"), 0.8),
            (Question("yes_no", "Mug", "left"), 0.5)]
    cands = candidates("Apple", seen, 6)
    assert [c.source for c in cands] == ["target"] * 4 + ["view"]
    assert [c.question.text for c in cands][4] == "Should I go left to the mug?"
    assert len(candidates("Apple", seen, 3)) == 3 and candidates(None, seen, 6)[0].direction == "left"
    with pytest.raises(InvalidValueError, match="limit must be >= 1"):
        candidates(None, seen, 0)
    mask = np.zeros((10, 30), bool)
    mask[4, 25:28] = True
    assert side_of(mask) == "right"
    ids, valid = encode_texts(["Should I go left to the mug?"], navigation_vocab(), 3)
    assert ids.shape == (3, 12) and valid.tolist() == [True, False, False]
    assert (ids[0] != 0).sum() == 8  # should i go left to the mug ?



class _CountingDetector:
    """A stand-in mask generator: one detection whose class and side follow the frame's content, backbone
    features that do too, and a count of the frames it was run on."""

    backbone = type("Backbone", (), {"channels": {"C5": 2}})()

    def __init__(self):
        self.runs = 0

    def predict_with_features(self, rgb, min_pixels=4):
        from types import SimpleNamespace

        self.runs += 1
        mask = np.zeros(rgb.shape[:2], bool)
        mask[:, int(rgb[0, 0, 0]) % rgb.shape[1]] = True
        name = ("Mug", "Apple")[int(rgb.mean()) % 2]
        features = torch.as_tensor(rgb[:4, :6, :2], dtype=torch.float32).permute(2, 0, 1)[None]
        return [[SimpleNamespace(class_name=name, mask=mask, score=float(rgb[0, 0, 1]) / 255)]], features


def _read(rgb):
    detections, features = _CountingDetector().predict_with_features(rgb)
    return tuple(detected_questions(detections[0])), F.adaptive_avg_pool2d(features, (2, 3))[0].flatten(1).T


def test_detector_views_run_the_detector_once_per_distinct_frame_and_read_as_it_does():
    rng = np.random.default_rng(0)
    a, b, c = (rng.integers(0, 256, (12, 30, 3), dtype=np.uint8) for _ in range(3))
    detector = _CountingDetector()
    views = DetectorViews(detector, min_pixels=4, patches=(2, 3), capacity=2)
    view = views(a)
    questions, features = _read(a)
    assert view.questions == questions and torch.equal(view.features, features) and view.features.shape == (6, 2)
    assert views(a.copy()) is views(a) and detector.runs == 1 and views.hits == 2  # the same bytes: remembered
    assert views(b).questions == _read(b)[0] and detector.runs == 2 and views.channels == 2
    views(c)  # a third distinct frame: the least recently seen (a) is forgotten
    assert detector.runs == 3 and views.misses == 3
    views(b)
    views(a)
    assert detector.runs == 4 and views.hits == 3
    assert views(a.reshape(30, 12, 3)) is not None and detector.runs == 5  # the same bytes in another shape
    with pytest.raises(InvalidValueError, match="capacity must be an integer >= 0"):
        DetectorViews(detector, capacity=-1)


# --- gates -------------------------------------------------------------------------------------------
def test_the_baseline_gates():
    logits, probs = torch.zeros(1, 2), torch.tensor([[0.40, 0.35, 0.25]])
    rng = np.random.default_rng(0)
    assert float(Gate("never").decide(logits, probs, 1.0, None, rng)[0]) == 0.0
    assert float(Gate("always").decide(logits, probs, 1.0, None, rng)[0]) == 1.0
    assert float(Gate("confusion", margin=0.1).decide(logits, probs, 1.0, None, rng)[0]) == 1.0
    assert float(Gate("confusion", margin=0.01).decide(logits, probs, 1.0, None, rng)[0]) == 0.0
    gate = Gate("random", rate=0.3, seed=4)
    draws = [float(gate.decide(logits, probs, 1.0, None, gate.episode_rng(2))[0]) for _ in range(2)]
    assert draws[0] == draws[1]
    r = gate.episode_rng(0)
    rate = np.mean([float(gate.decide(logits, probs, 1.0, None, r)[0]) for _ in range(2000)])
    assert rate == pytest.approx(0.3, abs=0.04)
    with pytest.raises(UnknownNameError, match="unknown gate 'sometimes'; valid choices: always, confusion"):
        Gate("sometimes")


def test_the_learned_gate_samples_eq_1_outside_training_from_its_episode_noise():
    """At a 0.3 ask probability the argmax would never ask; the sample asks at about 0.3 of the steps, the same
    steps again for the same (seed, episode), other steps for another episode."""
    logits = torch.log(torch.tensor([[0.3, 0.7]]))
    probs = torch.tensor([[0.5, 0.5]])
    gate, rng = Gate("learned", seed=2), np.random.default_rng(0)

    def asks(episode: int) -> list[float]:
        noise = gate.episode_noise(episode)
        return [float(gate.decide(logits, probs, 1.0, noise, rng)[0]) for _ in range(2000)]

    first = asks(5)
    assert np.mean(first) == pytest.approx(0.3, abs=0.04)
    assert asks(5) == first and asks(6) != first
    assert float(gate.decide(logits, probs, 1.0, None, rng)[0]) == 0.0  # no noise: the argmax
    with pytest.raises(InvalidValueError, match=r"gate rate must be a number in \[0, 1\], got 2"):
        Gate("random", rate=2)


# --- A2C -------------------------------------------------------------------------------------------
def test_returns_and_the_a2c_loss():
    assert returns([1.0, -2.0, 2.0], 0.5, 4.0).tolist() == pytest.approx([1 - 1 + 0.5 + 0.5, -2 + 1 + 1, 2 + 2])
    log_probs = torch.tensor([-1.0, -0.5], requires_grad=True)
    values = torch.tensor([0.5, 1.0], requires_grad=True)
    actor, critic = a2c_loss(log_probs, values, torch.tensor([1.5, 0.0]), 0.5)
    assert actor.item() == pytest.approx(-((-1.0 * 1.0) + (-0.5 * -1.0)) / 2)
    assert critic.item() == pytest.approx(0.5 * (1.0 + 1.0) / 2)
    actor.backward()
    assert values.grad is None  # the advantage is detached


def test_each_gate_decision_pays_its_own_question_and_the_moves_pay_none():
    log_probs = torch.tensor([-1.0, -0.5])
    gate = torch.tensor([-0.2, -0.4], requires_grad=True)
    values, targets = torch.tensor([0.5, 1.0]), torch.tensor([1.5, 0.0])  # progress advantages +1, -1
    penalties = torch.tensor([-1.0, 0.0])  # asked at the first step only
    actor, critic = a2c_loss(log_probs, values, targets, 0.5, gate, penalties)
    moves = -((-1.0 * 1.0) + (-0.5 * -1.0)) / 2
    assert actor.item() == pytest.approx(moves - ((-0.2 * (1.0 - 1.0)) + (-0.4 * -1.0)) / 2)
    actor.backward()
    assert gate.grad.tolist() == pytest.approx([0.0, 0.5])  # the question cancelled the first step's advantage
    # the critic learns the progress return alone, whatever was asked
    assert critic.item() == a2c_loss(log_probs, values, targets, 0.5)[1].item()


def test_normalised_advantages_keep_the_penalty_weighed_against_the_progress():
    log_probs = torch.tensor([-1.0, -0.5, -0.2], requires_grad=True)
    gate = torch.tensor([-0.2, -0.4, -0.1], requires_grad=True)
    values, targets = torch.zeros(3), torch.tensor([4.0, 0.0, -4.0])  # advantages +4, 0, -4: std 4
    penalties = torch.tensor([-4.0, 0.0, 0.0])
    actor, _ = a2c_loss(log_probs, values, targets, 0.5, gate, penalties, normalize=True)
    actor.backward()
    assert log_probs.grad.tolist() == pytest.approx([-1 / 3, 0.0, 1 / 3])  # -(A - mean) / std / 3
    assert gate.grad.tolist() == pytest.approx([0.0, 0.0, 1 / 3])  # the question cost what its step gained
    one, _ = a2c_loss(torch.tensor([-1.0]), torch.zeros(1), torch.tensor([3.0]), 0.5, normalize=True)
    assert one.item() == 0.0  # one step: nothing to compare it with


def test_the_critic_estimates_the_return_in_units_of_its_bound():
    log_probs = torch.tensor([-1.0, -0.5], requires_grad=True)
    values, targets = torch.tensor([0.25, 0.5]), torch.tensor([3.0, 0.0])
    actor, critic = a2c_loss(log_probs, values, targets, 0.5, value_scale=4.0)
    assert critic.item() == pytest.approx(0.5 * ((0.75 - 0.25) ** 2 + (0.0 - 0.5) ** 2) / 2)
    assert actor.item() == pytest.approx(-((-1.0 * (3.0 - 1.0)) + (-0.5 * (0.0 - 2.0))) / 2)  # A = R - 4 V
    config = replace(TINY, progress_reward=2.0, gamma=0.5)
    assert value_scale(config) == pytest.approx(2.0 * (2 - 0.5 ** (TINY.env.max_steps - 1)))


# --- bad input -----------------------------------------------------------------------------------------
def test_an_oracle_free_run_given_an_oracle_only_setting_is_refused():
    with pytest.raises(InvalidValueError, match=r"oracle-free run \(oracle=False\) cannot use answers='oracle'"):
        EpisodeMode(answers="oracle", oracle=False)
    with pytest.raises(InvalidValueError, match="cannot use learning"):
        EpisodeMode(oracle=False, learn=True)
    with pytest.raises(UnknownNameError, match="unknown answers 'guess'; valid choices: oracle, self"):
        EpisodeMode(answers="guess")


def test_a_question_index_out_of_range_is_named_with_the_range():
    from agents.scoa.env import OracleLink

    class _Env:
        unwrapped = None

    link = OracleLink(_Env(), available=True)
    cands = [Candidate(Question("yes_no", "Mug", "left"), "view")] * 3
    with pytest.raises(InvalidValueError, match=r"question index must be an integer in 0..2 .* got 3"):
        link.answer(cands, 3)
    with pytest.raises(InvalidValueError, match="got -1"):
        link.answer(cands, -1)
    with pytest.raises(InvalidValueError, match="oracle-free"):
        OracleLink(_Env(), available=False).answer(cands, 0)


def test_bad_training_settings_are_named():
    with pytest.raises(UnknownNameError, match="unknown forcing 'both'; valid choices: student, teacher"):
        ScoaConfig(forcing="both")
    with pytest.raises(InvalidValueError, match=r"question_penalty .* must be a number in \[-inf, 0.0\], got 1.0"):
        ScoaConfig(question_penalty=1.0)
    with pytest.raises(UnknownNameError, match="unknown training gate 'maybe'"):
        ScoaConfig(train_gate="maybe")


def test_a_checkpoint_names_the_reference_detector_by_sha256_and_embeds_any_other():
    from agents.scoa.candidates import DetectorConfig, build_detector, detector_from_state, detector_state

    reference = build_detector(DetectorConfig())
    state = detector_state(reference, DetectorConfig())
    assert set(state) == {"reference_sha256"} and len(state["reference_sha256"]) == 64  # no weights saved
    again = detector_from_state(state)
    for (name, a), b in zip(reference.state_dict().items(), again.state_dict().values()):
        assert torch.equal(a, b), name
    with pytest.raises(InvalidValueError, match="reference mask generator of sha256 000000000000"):
        detector_from_state({"reference_sha256": "0" * 64})
    untrained = DetectorConfig(checkpoint=None)
    embedded = detector_state(build_detector(untrained), untrained)
    rebuilt = detector_from_state(embedded).state_dict()
    assert all(torch.equal(v, rebuilt[k]) for k, v in embedded["model"].items())


def test_the_logged_shares_of_confirmed_top_candidates():
    from agents.scoa.train import top_confirmed

    confirmed = torch.tensor([[False, True, False]])
    scores = (([0.1, 0.8, 0.1], [0.5, 0.3, 0.2]), ([0.2, 0.7, 0.1], [0.2, 0.5, 0.3]))
    steps = [{"confirmed": confirmed, "alpha_a": torch.tensor([a]), "alpha_q": torch.tensor([q])} for a, q in scores]
    assert top_confirmed(steps) == (1.0, 0.5)
    assert top_confirmed([]) == (0.0, 0.0)
