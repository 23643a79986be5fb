"""The batched training forward of MOCA and Seq2Seq against the step-by-step reference: the same losses
and gradients (dropout on, same seed), the numbers the step-by-step code gave before the forward was
batched, the same parameters, and the pieces it is built of (encoder, token concatenation, StepProduct)."""

import gc
import hashlib
import weakref
import pytest
import torch
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence, pad_sequence

from agents.moca import Moca, MocaConfig, previous_actions
from agents.moca.model import IGNORE, LanguageEncoder, StepProduct, concat_tokens, unroll
from agents.seq2seq import Seq2Seq, Seq2SeqConfig

pytestmark = pytest.mark.usefixtures("one_thread")

# The sizes and batches of test_model.py and test_seq2seq_model.py.
V, A, K, C = 20, 7, 6, 8  # words, actions, classes, visual channels
LENGTHS = (5, 3)
SWITCHES = {
    "full": {},
    "no_dynamic_filters": {"dynamic_filters": False},
    "not_decoupled": {"decoupled": False},
    "not_object_centric": {"object_centric": False},
}


def words(lengths, width, g):
    tokens = torch.randint(1, V, (len(lengths), width), generator=g)
    return tokens * (torch.arange(width) < torch.tensor(lengths)[:, None])


def make_batch(steps=5, seed=0, mask_size=28) -> dict:
    g = torch.Generator().manual_seed(seed)
    valid = torch.arange(steps) < torch.tensor(LENGTHS)[:, None]
    actions = torch.randint(1, A, (2, steps), generator=g).masked_fill(~valid, IGNORE)
    interact = valid & (torch.arange(steps) % 2 == 0)
    return {
        "features": torch.randn(2, steps, C, 7, 7, generator=g),
        "goal": words((4, 2), 4, g),
        "instructions": words((6, 3), 6, g),
        "actions": actions,
        "prev_actions": previous_actions(actions),
        "classes": torch.randint(1, K, (2, steps), generator=g) * interact,
        "interact": interact,
        "subgoal_progress": torch.rand(2, steps, generator=g),
        "overall_progress": torch.rand(2, steps, generator=g),
        "lengths": torch.tensor(LENGTHS),
        "masks_small": torch.rand(2, steps, mask_size, mask_size, generator=g) < 0.2,
    }


def seq2seq_batch(steps=5, seed=0, mask_size=56) -> dict:
    g = torch.Generator().manual_seed(seed)
    valid = torch.arange(steps) < torch.tensor(LENGTHS)[:, None]
    actions = torch.randint(1, A, (2, steps), generator=g).masked_fill(~valid, IGNORE)
    return {
        "features": torch.randn(2, steps, C, 7, 7, generator=g),
        "goal": words((4, 2), 4, g),
        "instructions": words((6, 3), 6, g),
        "actions": actions,
        "prev_actions": previous_actions(actions),
        "interact": valid & (torch.arange(steps) % 2 == 0),
        "subgoal_progress": torch.rand(2, steps, generator=g),
        "overall_progress": torch.rand(2, steps, generator=g),
        "lengths": torch.tensor(LENGTHS),
        "masks_small": torch.rand(2, steps, mask_size, mask_size, generator=g) < 0.2,
    }


def moca(dropout: float, **switches) -> Moca:
    return Moca(MocaConfig(vocab_size=V, n_actions=A, n_classes=K, word_dim=8, hidden=16, attn_dim=8,
                           visual_channels=C, mask_size=28, dropout=dropout, **switches))


def seq2seq(dropout: float) -> Seq2Seq:
    return Seq2Seq(Seq2SeqConfig(vocab_size=V, n_actions=A, word_dim=8, hidden=16, frame_dim=16, visual_channels=C,
                                 dropout=dropout))


MODELS = {**{name: (lambda d, sw=sw: moca(d, **sw), make_batch) for name, sw in SWITCHES.items()},
          "seq2seq": (seq2seq, seq2seq_batch)}

#: Computed by the step-by-step forward before it was batched: torch.manual_seed(0), the model in train mode
#: with dropout 0, make_batch(steps=6), loss on the interaction steps' masks; loss terms, the gradient's global
#: norm and three parameters' gradient norms.
BEFORE = {
    "full": {"total": 3.6672151, "action": 1.9071476, "class_": 1.7292652, "subgoal": 0.0381067,
             "progress": 0.1159048, "grad_norm": 1.9242435, "words.weight": 0.0157825, "actions.weight": 0.0448676,
             "action_head.weight": 1.7093827},
    "no_dynamic_filters": {"total": 3.7413568, "action": 1.9377044, "class_": 1.7787765, "subgoal": 0.0261095,
                           "progress": 0.0982703, "grad_norm": 3.9854348, "words.weight": 0.0034422,
                           "actions.weight": 0.0490923, "action_head.weight": 2.3899987},
    "not_decoupled": {"total": 3.7177808, "action": 1.9012921, "class_": 1.7884521, "subgoal": 0.0345709,
                      "progress": 0.1056125, "grad_norm": 1.9943055, "words.weight": 0.0180409,
                      "actions.weight": 0.044139, "action_head.weight": 1.7052269},
    "not_object_centric": {"total": 3.3307335, "action": 1.9071476, "subgoal": 0.0381067, "progress": 0.1159048,
                           "mask": 1.3927836, "grad_norm": 1.8420364, "words.weight": 0.0149087,
                           "actions.weight": 0.0439013, "action_head.weight": 1.7093827},
    "seq2seq": {"total": 3.3692985, "action": 1.96521, "subgoal": 0.0495297, "progress": 0.0331324, "mask": 1.3875561,
                "grad_norm": 1.3425066, "words.weight": 0.0117379, "actions.weight": 0.0865915,
                "action_head.weight": 0.9223263},
}
#: The state dicts before: (entries, parameters, digest of "name:shape"), so that old checkpoints load.
STATE_DICTS = {
    "full": (60, 68764, "d6722e8003cd"),
    "no_dynamic_filters": (52, 182722, "7dd4c0eb51ff"),
    "not_decoupled": (36, 35795, "e2b96a680c32"),
    "not_object_centric": (64, 799319, "718be2104fa9"),
    "seq2seq": (38, 406267, "f9e933d59d02"),
}


def loss_and_grads(model, batch, forward, seed=5):
    model.zero_grad(set_to_none=True)
    torch.manual_seed(seed)
    terms = model.loss(forward(model, batch, batch["interact"]), batch)
    terms["total"].backward()
    return ({k: v.detach() for k, v in terms.items()},
            {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None})


def batched(model, batch, mask_steps):
    return model(batch, mask_steps)


def assert_same(got, expected):
    (got_terms, got_grads), (terms, grads) = got, expected
    assert got_terms.keys() == terms.keys() and got_grads.keys() == grads.keys()
    for key in terms:
        torch.testing.assert_close(got_terms[key], terms[key], atol=1e-6, rtol=1e-5)
    for name, grad in grads.items():  # relative to each gradient's scale (a few are 0 by rights, up to rounding)
        scale = max(float(grad.abs().max()), 1e-3)
        torch.testing.assert_close(got_grads[name] / scale, grad / scale, atol=1e-4, rtol=0, msg=name)


def long_goal(batch: dict) -> dict:
    """The batch with a goal longer than the instructions (the streams' texts padded the other way)."""
    return batch | {"goal": concat_tokens(batch["instructions"], batch["goal"][:, :1]),
                    "instructions": batch["goal"][:, :3]}


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("texts", ["as_made", "long_goal"])
def test_batched_forward_equals_step_by_step_in_training(name, texts):
    build, make = MODELS[name]
    torch.manual_seed(0)
    model = build(0.3).train()
    batch = make(steps=6)
    batch = long_goal(batch) if texts == "long_goal" else batch
    assert_same(loss_and_grads(model, batch, batched), loss_and_grads(model, batch, unroll))
    # and the same dropout: another seed changes the loss
    other = loss_and_grads(model, batch, batched, seed=6)[0]["total"]
    assert not torch.allclose(other, loss_and_grads(model, batch, batched)[0]["total"])


@pytest.mark.parametrize("name", MODELS)
def test_batched_forward_equals_step_by_step_in_eval(name):
    build, make = MODELS[name]
    torch.manual_seed(0)
    model = build(0.3).eval()
    batch = make(steps=7)
    with torch.no_grad():
        got, expected = model(batch), unroll(model, batch)
    assert got.keys() == expected.keys()
    for key in expected:
        torch.testing.assert_close(got[key], expected[key], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("name", MODELS)
def test_numbers_from_before_batching(name):
    build, make = MODELS[name]
    torch.manual_seed(0)
    model = build(0.0).train()
    terms, grads = loss_and_grads(model, make(steps=6), batched)
    got = {k: float(v) for k, v in terms.items()}
    got["grad_norm"] = float(torch.sqrt(sum((g**2).sum() for g in grads.values())))
    got |= {n: float(grads[n].norm()) for n in ("words.weight", "actions.weight", "action_head.weight")}
    assert got == pytest.approx(BEFORE[name], rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_parameters_unchanged(name):
    state = MODELS[name][0](0.3).state_dict()
    text = ";".join(f"{k}:{tuple(v.shape)}" for k, v in state.items())
    assert (len(state), sum(v.numel() for v in state.values()), hashlib.sha1(text.encode()).hexdigest()[:12]) == (
        STATE_DICTS[name]
    )


def test_encoder_equals_the_packed_bilstm():
    torch.manual_seed(0)
    encoder = LanguageEncoder(5, 6)
    lengths = torch.tensor([7, 1, 4, 7])
    mask = torch.arange(7) < lengths[:, None]
    words = torch.randn(4, 7, 5) * mask[..., None]
    packed = pack_padded_sequence(words, lengths, batch_first=True, enforce_sorted=False)
    expected, _ = pad_packed_sequence(encoder.lstm(packed)[0], batch_first=True, total_length=7)
    got = encoder(words, mask)
    torch.testing.assert_close(got.outputs, expected, atol=1e-6, rtol=1e-5)
    assert (got.outputs[~mask] == 0).all()
    grad_got = torch.autograd.grad(got.outputs.square().sum(), list(encoder.lstm.parameters()))
    grad_expected = torch.autograd.grad(expected.square().sum(), list(encoder.lstm.parameters()))
    for a, b in zip(grad_got, grad_expected):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5)


def test_concat_tokens_matches_the_per_row_definition():
    g = torch.Generator().manual_seed(0)
    first = torch.randint(1, 9, (5, 4), generator=g) * (torch.arange(4) < torch.tensor([4, 0, 2, 1, 3])[:, None])
    second = torch.randint(1, 9, (5, 3), generator=g) * (torch.arange(3) < torch.tensor([1, 3, 0, 2, 3])[:, None])
    expected = pad_sequence([torch.cat([f[f != 0], s[s != 0]]) for f, s in zip(first, second)], batch_first=True)
    assert torch.equal(concat_tokens(first, second), expected)


@pytest.mark.parametrize("shape", [(), (3,)])
def test_step_product_gradients(shape):
    torch.manual_seed(0)
    operand = torch.randn(*shape, 4, 5, requires_grad=True)
    bias = torch.randn(*shape, 1, 5, requires_grad=True)  # broadcast over the rows
    xs = [torch.randn(*shape, 2, 4, requires_grad=True) for _ in range(3)]
    other = torch.randn(*shape, 5, 4)

    def run(product):  # a recurrence: each step's input depends on the last step's output
        y, outs = 0, []
        for t, x in enumerate(xs):
            y = product(x + (torch.matmul(y, other) if outs else 0), bias if t else None).tanh()
            outs.append(y)
        return outs[0].sum() + outs[2].square().sum()  # step 1's output only reaches the loss through step 2

    leaves = [operand, bias, *xs]
    expected = torch.autograd.grad(run(lambda x, b: torch.matmul(x, operand) + (0 if b is None else b)), leaves)
    loss = run(StepProduct(operand))
    got = torch.autograd.grad(loss, leaves, retain_graph=True)
    again = torch.autograd.grad(loss, leaves)  # a second backward of the same graph
    for a, b, c in zip(got, again, expected):
        torch.testing.assert_close(a, c, atol=1e-6, rtol=1e-5)
        torch.testing.assert_close(b, c, atol=1e-6, rtol=1e-5)


def test_step_product_outside_autograd_and_freed_with_its_graph():
    operand = nn.Parameter(torch.randn(4, 5))
    x = torch.randn(2, 4)
    with torch.no_grad():
        plain = StepProduct(operand)
        assert not plain.tracked and torch.equal(plain(x), x @ operand)
    product = StepProduct(operand)
    out = product(x).sum()
    alive = weakref.ref(product)
    del product
    out.backward()
    assert operand.grad is not None
    del out
    gc.collect()
    assert alive() is None
