"""Policy training-step benchmark: ms per optimiser step of MOCA and the Seq2Seq baseline, batched
forward against the step-by-step one, on a synthetic batch shaped like the real ones.

  batched    ``model(batch, batch["interact"])`` (what ``train_policy`` runs): the recurrence alone
             in the loop over time, everything else batched (agents.moca.model)
  stepwise   the baseline, measured in the same run: the same model, parameters and batch unrolled
             one ``model.step`` per time step (:func:`agents.moca.model.unroll`, the inference
             path and how training ran before the forward was batched; its attention keys are now
             computed once per episode, and the language encoder is the same in both)

A training step is the forward, the loss (eq. 1), ``zero_grad``, the backward and an Adam step.
The two are timed in alternating rounds on one thread (``--threads``); each figure is the median
of ``--repeats`` rounds, and the ratio stepwise / batched says how many times cheaper a step is.
Before timing, both give the loss and gradients of the same seed's dropout, checked to agree.

The batch: ``--batch`` episodes of ``--steps`` steps at most (the shortest 15 fewer, padded),
goals of ``--goal`` words and instructions of ``--instructions`` (a few rows shorter), a
vocabulary of 200 words, ``--channels`` × ``--size``² features (the CPU mask generator's: 256 × 4²),
one interaction step in 10; the models are :data:`agents.imitation.train.CPU`'s.

    python tools/bench_policy.py
    python tools/bench_policy.py --models moca --repeats 9
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.imitation.train import CPU, build_model, needs_masks  # noqa: E402
from agents.moca.model import IGNORE, previous_actions, unroll  # noqa: E402
from moca_sim.data.datasets import ACTION_VOCAB, CLASS_VOCAB  # noqa: E402

VOCAB = 200


def synthetic_batch(args: argparse.Namespace, mask_size: int, seed: int = 0) -> dict:
    """A batch with make_batch's keys and dtypes (agents.imitation.batches)."""
    g = torch.Generator().manual_seed(seed)
    n, steps = args.batch, args.steps
    lengths = torch.randint(max(steps - 15, 1), steps + 1, (n,), generator=g)
    lengths[0] = steps
    valid = torch.arange(steps) < lengths[:, None]
    actions = torch.randint(2, len(ACTION_VOCAB), (n, steps), generator=g).masked_fill(~valid, IGNORE)
    interact = valid & (torch.rand(n, steps, generator=g) < 0.1)

    def words(width: int) -> torch.Tensor:
        real = torch.randint(max(width // 2, 1), width + 1, (n,), generator=g)
        real[0] = width
        return torch.randint(1, VOCAB, (n, width), generator=g) * (torch.arange(width) < real[:, None])

    return {
        "features": torch.relu(torch.randn(n, steps, args.channels, args.size, args.size, generator=g))
        * valid[:, :, None, None, None],
        "goal": words(args.goal),
        "instructions": words(args.instructions),
        "actions": actions,
        "prev_actions": previous_actions(actions),
        "classes": torch.randint(1, len(CLASS_VOCAB), (n, steps), generator=g) * interact,
        "interact": interact,
        "subgoal_progress": torch.rand(n, steps, generator=g) * valid,
        "overall_progress": torch.arange(1, steps + 1) / lengths[:, None] * valid,
        "lengths": lengths,
        "masks_small": (torch.rand(n, steps, mask_size, mask_size, generator=g) < 0.2) & interact[..., None, None],
    }


def loss_and_grads(model: torch.nn.Module, batch: dict, forward) -> tuple[float, list[torch.Tensor]]:
    model.zero_grad(set_to_none=True)
    torch.manual_seed(1)
    total = model.loss(forward(model, batch, batch["interact"]), batch)["total"]
    total.backward()
    return total.item(), [p.grad.clone() for p in model.parameters() if p.grad is not None]


def train_step(model: torch.nn.Module, optimizer: torch.optim.Optimizer, batch: dict, forward) -> float:
    """One optimiser step as ``train_policy`` takes it; its ms."""
    t0 = time.perf_counter()
    terms = model.loss(forward(model, batch, batch["interact"]), batch)
    optimizer.zero_grad(set_to_none=True)
    terms["total"].backward()
    optimizer.step()
    return (time.perf_counter() - t0) * 1e3


def batched(model: torch.nn.Module, batch: dict, mask_steps: torch.Tensor) -> dict:
    return model(batch, mask_steps)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--models", nargs="+", choices=("moca", "seq2seq"), default=["moca", "seq2seq"],
                   help="models to time (default both)")
    p.add_argument("--batch", type=int, default=CPU.batch_size, help=f"episodes per batch (default {CPU.batch_size})")
    p.add_argument("--steps", type=int, default=50, help="time steps of the longest episode (default 50)")
    p.add_argument("--goal", type=int, default=12, help="words of the longest goal (default 12)")
    p.add_argument("--instructions", type=int, default=150,
                   help="words of the longest instructions, all step descriptions joined (default 150)")
    p.add_argument("--channels", type=int, default=256, help="feature channels (default 256)")
    p.add_argument("--size", type=int, default=4, help="feature map size (default 4)")
    p.add_argument("--repeats", type=int, default=5, help="timed rounds per model (default 5)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    print(f"batch {args.batch} × ≤{args.steps} steps, goal ≤{args.goal} and instructions ≤{args.instructions} "
          f"words, features {args.channels}×{args.size}×{args.size}, {args.threads} thread(s); ms per training step, "
          f"median of {args.repeats}")
    for kind in args.models:
        torch.manual_seed(0)
        model = build_model(kind, CPU, VOCAB, (args.channels, args.size)).train()
        batch = synthetic_batch(args, CPU.mask_size)
        if not needs_masks(model):
            del batch["masks_small"]
        (fast, fast_grads), (slow, slow_grads) = loss_and_grads(model, batch, batched), loss_and_grads(model, batch,
                                                                                                     unroll)
        agree = abs(fast - slow) <= 1e-5 * abs(slow) + 1e-6 and all(
            torch.allclose(a, b, rtol=1e-3, atol=1e-4 * max(float(b.abs().max()), 1e-3))
            for a, b in zip(fast_grads, slow_grads))
        optimizer = torch.optim.Adam(model.parameters(), lr=CPU.lr)
        times: dict[str, list[float]] = {"batched": [], "stepwise": []}
        train_step(model, optimizer, batch, batched)  # warm-up
        for r in range(args.repeats):
            order = (("batched", batched), ("stepwise", unroll))
            for name, forward in order if r % 2 == 0 else order[::-1]:
                times[name].append(train_step(model, optimizer, batch, forward))
        fast_ms, slow_ms = (statistics.median(times[k]) for k in ("batched", "stepwise"))
        print(f"{kind:8s} batched {fast_ms:7.1f}   stepwise {slow_ms:7.1f}   stepwise/batched {slow_ms / fast_ms:5.2f}×"
              f"   loss {fast:.6f} vs {slow:.6f}, gradients {'agree' if agree else 'DIFFER'}")
        if not agree:
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
