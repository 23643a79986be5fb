"""Arm mode: ALFRED's interactions carried out by the robot's arm (``SimConfig(interaction_mode="arm")``).

The target is chosen exactly as in abstract mode (the same action names, the same mask rule and
visibility distance); so are ALFRED's preconditions (an empty hand to pick up, an open fridge to
put into, a knife to slice with), which fail with the same messages before anything moves. Then
the arm acts (:mod:`moca_sim.arm.primitives`) and the action succeeds only if its physical
outcome holds: the object between the fingers and off its support, on or in the receptacle after
the physics settled it, the door or drawer at the end of its range, the switch or the object
pressed by the fingers or the blade. ALFRED's state rules (heating, cooling, cleaning, what a
toggle switches) then apply as in abstract mode.

Differences from abstract mode, each physical: a held object is held by friction and collides;
a put that fails after the hand let go leaves the object where it fell (the hand is empty); the
handles of doors and drawers collide (the fingers need something to close on); the robot is
drawn in the frames. Navigation still moves the agent on the grid at once: the robot, its arm
and what it holds are set at the new pose without physics.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from moca_sim.arm.control import PARK, Arm
from moca_sim.arm.ik import ArmIK
from moca_sim.arm.geometry import HAND_HEIGHT, column_free, solid_handles
from moca_sim.arm.primitives import articulate, cut, holds, pick, place, posture, press, stash, unstash
from moca_sim.arm.robot import FINGER_OPEN, add_robot, restore_servos
from moca_sim.catalog import get_class
from moca_sim.sim import effects
from moca_sim.sim.metadata import receptacle_chain

if TYPE_CHECKING:
    from moca_sim.sim.simulator import Simulator



class ArmMode:
    """The robot of one simulator: added to every model the simulator builds, placed where the agent
    stands, and the executor of its interactions. The IK (and its cached postures) outlive resets."""

    def __init__(self, sim: Simulator):
        self.sim = sim
        self.ik = ArmIK()
        self.arm: Arm | None = None
        self.grasp_kind = "top"
        #: Given to every model's :class:`Arm` (:attr:`Arm.observer`): called after each control tick.
        self.observer = None

    @staticmethod
    def extend(mj: mujoco.MjSpec) -> None:
        """The builder's ``extend`` hook: the robot joins the scene, and the handles become solid."""
        solid_handles(mj)
        add_robot(mj)

    # --- lifecycle -------------------------------------------------------------------------------
    def attach(self) -> None:
        """A new model was built: find the robot in it, give it its servos' gains, park it out of the
        way and fold its arm."""
        sim = self.sim
        restore_servos(sim.built.model)
        self.arm = Arm(sim.built, sim.data, self.ik)
        self.arm.observer = self.observer
        self.arm.place_base(np.array([*PARK, 0.0]))
        self.arm.set_arm(posture(self.arm, "stow"), fingers=FINGER_OPEN)
        mujoco.mj_forward(sim.built.model, sim.data)

    def watch(self, observer) -> None:
        """Call ``observer(arm)`` after every control tick, in this model and in every one built after it (a
        slice rebuilds the model); None stops."""
        self.observer = observer
        if self.arm is not None:
            self.arm.observer = observer

    def home(self) -> np.ndarray:
        """The base pose (x, y, yaw) of the agent's grid pose."""
        x, y = self.sim.pose.position
        return np.array([x, y, np.radians(90.0 - self.sim.pose.rotation)])

    def place_agent(self) -> None:
        """Stand the robot where the agent is, head tilted to its horizon, carrying what it holds."""
        carried = [self.sim.built.free_qpos[o] for o in (self.sim.held, self.arm.tray) if o is not None]
        self.arm.place_base(self.home(), carried)
        self.arm.set_head(np.radians(self.sim.pose.horizon))
        mujoco.mj_kinematics(self.sim.built.model, self.sim.data)
        mujoco.mj_camlight(self.sim.built.model, self.sim.data)  # the head camera where the agent's eye is

    def save(self) -> dict:
        """The robot's joint positions and servo targets (to carry across a rebuild)."""
        arm = self.arm
        names = list(arm.ids.qpos)
        return {"qpos": {n: float(arm.data.qpos[arm.ids.qpos[n]]) for n in names},
                "ctrl": {n: float(arm.data.ctrl[arm.ids.actuator[n]]) for n in names},
                "q_ref": arm.q_ref.copy(), "finger_ref": arm.finger_ref, "stats": arm.stats}

    def restore(self, saved: dict) -> None:
        """Put the robot of a rebuilt model as :meth:`save` found it."""
        arm = self.arm
        for n, v in saved["qpos"].items():
            arm.data.qpos[arm.ids.qpos[n]] = v
            arm.data.ctrl[arm.ids.actuator[n]] = saved["ctrl"][n]
        arm.q_ref, arm.finger_ref, arm.stats = saved["q_ref"], saved["finger_ref"], saved["stats"]
        arm.base_ref = arm.base_pose()
        mujoco.mj_forward(arm.model, arm.data)

    def drop(self) -> None:
        """Open the hand and fold the arm, letting go of whatever it holds (for scripts and benchmarks)."""
        sim = self.sim
        go = sim.held
        self.arm.grip(False)
        self.arm.tick(10)
        if go is not None:
            sim.release()
            sim.states[go].isPickedUp = False
        from moca_sim.arm.primitives import go_home

        go_home(self.arm, self.home())
        effects._run(sim, effects.PUT_SETTLE)
        sim.state_changed()

    # --- interactions ----------------------------------------------------------------------------
    def apply(self, action: str, object_id: str) -> tuple[bool, str]:
        """Carry out ``action`` on ``object_id`` (already selected) with the arm: (success, error message)."""
        return {
            "PickupObject": self._pickup,
            "PutObject": self._put,
            "OpenObject": lambda oid: self._articulate(oid, True),
            "CloseObject": lambda oid: self._articulate(oid, False),
            "ToggleObjectOn": lambda oid: self._toggle(oid, True),
            "ToggleObjectOff": lambda oid: self._toggle(oid, False),
            "SliceObject": self._slice,
        }[action](object_id)

    def _pickup(self, object_id: str) -> tuple[bool, str]:
        sim = self.sim
        if sim.held is not None:
            return False, f"the hand already holds {sim.held}"
        for parent in receptacle_chain(sim, object_id):
            if get_class(sim.built.type_of(parent)).openable and not sim.states[parent].isOpen:
                return False, f"{object_id} is inside {parent}, which is closed"
        outcome, grasp = pick(self.arm, object_id, self.home())
        sim.state_changed()
        if not outcome.ok:
            return False, outcome.message
        self.grasp_kind = grasp.kind
        sim.grasp(object_id, {})
        sim.states[object_id].isPickedUp = True
        return True, ""

    def _put(self, receptacle: str) -> tuple[bool, str]:
        sim = self.sim
        if sim.held is None:
            return False, "PutObject needs an object in the hand"
        held = sim.held
        held_type = sim.built.type_of(held)
        rec_cls = get_class(sim.built.type_of(receptacle))
        if held_type not in rec_cls.accepts:
            return False, f"a {rec_cls.name} does not accept a {held_type}"
        if rec_cls.openable and not sim.states[receptacle].isOpen:
            return False, f"{receptacle} is closed"
        spots = _spread((pos, float(2 * np.arctan2(quat[3], quat[0])))
                        for pos, quat in effects.put_spots(sim, receptacle, held))
        if not spots:
            return False, f"no free space for the {held_type} on or in {receptacle}"
        size = np.asarray(sim.spec.instance(held).size)
        half = np.full(2, 0.5 * float(np.hypot(size[0], size[1])) + 0.02)
        from_above = column_free(self.arm, spots[0][0], half, spots[0][0][2] + size[2], HAND_HEIGHT,
                                 {sim.built.instance_index(held)})
        outcome = place(self.arm, held, spots, self.home(), not from_above, self.grasp_kind)
        if holds(self.arm, held):  # not let go: it is still in the hand
            sim.state_changed()
            return False, outcome.message
        sim.release()
        sim.states[held].isPickedUp = False
        effects._run(sim, effects.PUT_SETTLE)
        sim.state_changed()
        if not outcome.ok:
            return False, outcome.message
        if receptacle in receptacle_chain(sim, held):
            effects._after_put(sim, held, receptacle)
            return True, ""
        return False, f"the {held_type} does not stay on or in {receptacle}"

    def _articulate(self, object_id: str, opening: bool) -> tuple[bool, str]:
        sim = self.sim
        joints = [j for j in sim.built.joints if j.object_id == object_id]
        if not joints:
            return False, f"{object_id} has nothing to open"
        st = sim.states[object_id]
        if st.isOpen == opening:
            return False, f"{object_id} is already {'open' if opening else 'closed'}"
        if opening and sim.built.type_of(object_id) == "Microwave" and st.isToggled:
            return False, "the microwave is running; switch it off first"
        def work() -> tuple[bool, str]:
            for j in joints:
                outcome = articulate(self.arm, j, j.range[1] if opening else j.range[0], self.home())
                sim.state_changed()
                if not outcome.ok:
                    return False, outcome.message
            return True, ""

        ok, err, note = self._hand_freed(work)
        if not ok:
            return False, err
        st.isOpen = opening
        if not opening and sim.built.type_of(object_id) == "Fridge":
            from moca_sim.sim.metadata import inside

            for o in inside(sim, object_id):
                sim.states.cool(o)
        return True, note

    def _hand_freed(self, work) -> tuple[bool, str, str]:
        """Run ``work()`` (an articulation, a press) with an empty hand: what the hand holds is set on the
        robot's tray first and taken back after. (success, error, note): the note says what could not
        be taken back (the action still happened)."""
        sim, held = self.sim, self.sim.held
        if held is None:
            return (*work(), "")
        outcome = stash(self.arm, held, self.home())
        sim.state_changed()
        if not holds(self.arm, held):  # let go of, on the tray or not
            sim.release()
            sim.states[held].isPickedUp = False
        if not outcome.ok:
            return False, f"the hand is full and {outcome.message}", ""
        ok, err = work()
        back, grasp = unstash(self.arm, self.home())
        sim.state_changed()
        if back.ok:
            self.grasp_kind = grasp.kind
            sim.grasp(held, {})
            sim.states[held].isPickedUp = True
            return ok, err, ""
        return ok, err, f"{held} stays on the robot's tray: {back.message}"

    def _toggle(self, object_id: str, on: bool) -> tuple[bool, str]:
        sim = self.sim
        st = sim.states[object_id]
        if st.isToggled == on:
            return False, f"{object_id} is already {'on' if on else 'off'}"
        if sim.built.type_of(object_id) == "Microwave" and on and st.isOpen:
            return False, "close the microwave before switching it on"
        def work() -> tuple[bool, str]:
            outcome = press(self.arm, object_id, self.home())
            sim.state_changed()
            return outcome.ok, outcome.message

        ok, err, note = self._hand_freed(work)
        if not ok:
            return False, err
        ok, err = effects._toggle(sim, object_id, on)
        return ok, err or note

    def _slice(self, object_id: str) -> tuple[bool, str]:
        sim = self.sim
        held = sim.held
        if held is None or sim.built.type_of(held) not in effects.KNIVES:
            return False, "SliceObject needs a knife in the hand"
        if sim.states[object_id].isSliced:
            return False, f"{object_id} is already sliced"
        if object_id == held:
            return False, "put the object down before slicing it"
        outcome = cut(self.arm, held, object_id, self.home(), self.grasp_kind)
        sim.state_changed()
        if not outcome.ok:
            return False, outcome.message
        return effects.finish_slice(sim, object_id)


def _spread(spots, apart: float = effects.PUT_APART,
            most: int = 12) -> list[tuple[np.ndarray, float]]:
    """The first spots, best first, each at least ``apart`` from those before it."""
    kept: list[tuple[np.ndarray, float]] = []
    for pos, yaw in spots:
        if all(np.linalg.norm(pos - k[0]) >= apart for k in kept):
            kept.append((pos, yaw))
            if len(kept) == most:
                break
    return kept


