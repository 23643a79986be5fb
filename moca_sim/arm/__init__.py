"""Arm mode's robot and skills: a mobile manipulator built by the project (:mod:`.robot`), its
inverse kinematics with mink (:mod:`.ik`) and the manipulation primitives (:mod:`.primitives`).

A layer between ``scene`` and ``sim``: it knows MuJoCo models and the scene's tables, not the
simulator; :mod:`moca_sim.sim.arm_mode` executes ALFRED's actions with it.
"""
