"""The simulator: an egocentric agent in a built scene, ALFRED's actions, mask interaction,
physical effects and state rules, rendering on demand, metadata, and scripted rollouts.

Start with :class:`moca_sim.sim.simulator.Simulator`; ``docs/simulator.md`` is the guide.
"""
