"""The training-time ablations of MOCA's Table 2: each name switches one :class:`~agents.imitation.train.PolicyConfig`
field off. (The inference-time ablations, random instance and no obstruction detection, are agents:
``moca-random-instance`` and ``moca-no-obstruction``, :mod:`agents.imitation.agent`.)"""

ABLATIONS = {
    "no-dynamic-filters": {"dynamic_filters": False},
    "no-decoupling": {"decoupled": False},
    "no-object-centric": {"object_centric": False},
    "no-colour-swap": {"colour_swap": False},
}
