"""The instruction synthesizer (speaker, seed 002): trajectories to route instructions, augmentation, explanation."""
