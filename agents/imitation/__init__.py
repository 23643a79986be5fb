"""Imitation learning for MOCA and the Seq2Seq baseline: batches of expert demonstrations on cached
features (:mod:`.batches`), the resumable training loop (:mod:`.train`), MOCA's training ablations
(:mod:`.ablations`) and trained policies as evaluation-harness agents (:mod:`.agent`)."""
