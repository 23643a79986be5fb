"""Speaker augmentation of imitation (``moca-sim train nav-il --augment SPEAKER_CHECKPOINT``).

Each optimiser step adds ``episodes`` episodes to the imitation batch: paths sampled in the training houses
(MocaSim/VDN-v0's own sampler on the run's ``env`` split, episodes ``step × episodes + j`` of seed
``seed + AUGMENT_SEED``, so never the batch's own), walked by the shortest-path teacher, their language thrown
away and replaced by the instruction the speaker writes for the walked trajectory (greedy,
:meth:`~agents.speaker.model.Speaker.generate`). The speaker is frozen. Seed 002 trains on the augmented data
and then fine-tunes on the original; here both are mixed in every batch, as the speaker-follower's
augmentation is usually run.
"""

from __future__ import annotations

import torch

from agents.nav.policy import NavPolicy

#: Added to the run's seed for the augmentation's episodes.
AUGMENT_SEED = 7919


class Augmenter:
    """Speaker-labelled episodes for one imitation run (see the module doc)."""

    def __init__(self, speaker_path: str, env_config, seed: int, episodes: int):
        from agents.speaker.train import load_speaker

        self.speaker, _ = load_speaker(speaker_path)
        self.env = env_config.make()
        self.seed, self.episodes = seed + AUGMENT_SEED, int(episodes)

    def close(self) -> None:
        self.env.close()

    def batch(self, policy: NavPolicy, step: int) -> dict:
        """This step's augmentation episodes as an imitation batch, their instructions the speaker's."""
        from agents.nav.il import rollout

        indices = [step * self.episodes + j for j in range(self.episodes)]
        batch = rollout(self.env, policy, indices, self.seed, "teacher")
        written = self.speaker.generate(batch["rgb"], batch["target"], batch["valid"])
        instruction = torch.zeros_like(batch["instruction"])
        for i, words in enumerate(written):
            words = words[:instruction.shape[1]]
            instruction[i, :len(words)] = torch.as_tensor(words, dtype=instruction.dtype)
        return batch | {"instruction": instruction}


def concat(a: dict, b: dict, pad_action: int) -> dict:
    """Two imitation batches as one, the shorter padded in time (previous action ``pad_action``, invalid)."""
    t = max(a["valid"].shape[1], b["valid"].shape[1])

    def grow(x: torch.Tensor, fill) -> torch.Tensor:
        if x.shape[1] == t:
            return x
        pad = x.new_full((x.shape[0], t - x.shape[1], *x.shape[2:]), fill)
        return torch.cat([x, pad], 1)

    out = {"instruction": torch.cat([a["instruction"], b["instruction"]])}
    for key, fill in (("rgb", 0), ("prev_action", pad_action), ("target", 0), ("valid", 0.0), ("dialog", 0)):
        out[key] = torch.cat([grow(a[key], fill), grow(b[key], fill)])
    out["metrics"] = a["metrics"] + b["metrics"]
    return out
