"""Reference agents, each a package: the random and expert-replay baselines (the floor and the ceiling
of every results table), and the learned agents."""
