"""SCoA, the self-motivated asking agent (seed 000) on MocaSim/VDN-v0: ``weta`` (whether to ask, eqs. 1–3),
``candidates`` (questions from the mask generator's detections), ``wata`` (what to ask, eqs. 4–6), ``policy``
(the state update and the attention-LSTM policy, eqs. 7–8), ``episode`` (one episode, with or without the
oracle), ``train`` (IL + A2C, eqs. 9–12), ``baselines`` (the gates it is compared with), ``agent`` (evaluating a
checkpoint), ``config`` and ``commands`` (``moca-sim train scoa``). See docs/scoa.md."""
