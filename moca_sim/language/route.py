"""Instructions for navigation episodes (:mod:`moca_sim.tasks.navigation`), written from the reference
path and the scene: R2R-like step-by-step route instructions and REVERIE-like goal descriptions.

A route instruction follows the path leg by leg (a turn, then a straight run): the turn, how far,
a landmark the leg passes (a fixture or appliance that is the only one of its class, or a doorway)
with the side it is on, the room it enters, and where to stop ("Turn right and walk four steps past
the sofa on your left. Go straight for about two metres into the bedroom. Stop by the floor lamp.").
A goal description names the goal and the room it is in ("Go to the bedroom and find the alarm
clock on the dresser."). Only what lies within :data:`MENTION_RANGE` of the path is named; each
:class:`RouteInstruction` lists what it names (``mentions``: objectIds, and ``doorway:<wall>:<opening>``
for doorways) so that this is checked. Rooms come from the episode's room lookup
(:func:`moca_sim.tasks.navigation.room_at` by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.language.annotate import _distance
from moca_sim.language.referring import Referrer
from moca_sim.language.templates import SIDES, TURNS, Words, display_name, sentence
from moca_sim.scene.geometry import footprint
from moca_sim.scene.spec import SceneSpec
from moca_sim.tasks.navigation import NavigationEpisode, RoomLookup, cell_point, heading, room_at

#: Everything an instruction names lies within this floor-plan distance (m) of some cell of the path.
MENTION_RANGE = 2.0
#: A landmark within this distance (m) of a leg's cells is one the leg passes.
PASS_RANGE = 1.0
#: A doorway within this distance (m) of where the path changes room is the one it goes through.
DOOR_RANGE = 1.0

STYLES = ("r2r", "reverie")
_TURN = {0: None, 90: "right", 180: "around", 270: "left"}


@dataclass(frozen=True)
class RouteInstruction:
    """An instruction of one style (``"r2r"``, ``"reverie"``; ``"cvdn"`` for a dialog's hint), its text and what
    it names: objectIds and doorways (``doorway:<wall index>:<opening index>``)."""

    style: str
    text: str
    mentions: tuple[str, ...]


#: Openings whose middles are closer than this (m) are one doorway (a house's shared wall is two walls).
SAME_DOORWAY = 0.5


def doorways(spec: SceneSpec) -> dict[str, tuple[float, float]]:
    """The doorways (openings in walls) of a scene by name, each at the floor position of its middle; the
    openings of two walls back to back are one doorway, named by the first."""
    out: dict[str, tuple[float, float]] = {}
    for w, wall in enumerate(spec.walls):
        (x0, y0), (x1, y1) = wall.start, wall.end
        length = math.hypot(x1 - x0, y1 - y0)
        for k, opening in enumerate(wall.openings):
            t = (opening.offset + opening.width / 2) / length
            middle = (x0 + t * (x1 - x0), y0 + t * (y1 - y0))
            if all(math.dist(middle, p) >= SAME_DOORWAY for p in out.values()):
                out[f"doorway:{w}:{k}"] = middle
    return out


def mention_gap(spec: SceneSpec, mention: str, point: tuple[float, float]) -> float:
    """The floor-plan distance (m) from ``point`` to a mentioned thing (an instance's footprint, a doorway's middle)."""
    if mention.startswith("doorway:"):
        return math.dist(doorways(spec)[mention], point)
    inst = spec.instance(mention)
    return footprint(inst.pos, inst.yaw, inst.size).distance_to_point(*point)


def _legs(episode: NavigationEpisode) -> list[tuple[str | None, list]]:
    """The path as legs: the net turn before each straight run, and the run's cells (the leg's start first)."""
    path, rotation = list(episode.path), episode.start_rotation
    legs: list[tuple[str | None, list]] = []
    for a, b in zip(path, path[1:]):
        h = heading(a, b)
        if not legs or h != rotation:
            legs.append((_TURN[(h - rotation) % 360], [a]))
        legs[-1][1].append(b)
        rotation = h
    return legs


class _Route:
    """The pieces one instruction is made of, for one episode, in one wording."""

    def __init__(self, spec: SceneSpec, episode: NavigationEpisode, words: Words, rooms: RoomLookup):
        if spec.scene_id != episode.scene_id:
            raise ValueError(f"episode {episode.episode_id} is in scene {episode.scene_id}, not {spec.scene_id}")
        self.spec, self.episode, self.words, self.rooms = spec, episode, words, rooms
        self.ref = Referrer(spec, words)
        self.step = episode.grid_step
        self.points = [cell_point(c, self.step) for c in episode.path]
        self.doors = doorways(spec)
        goal = episode.goal_object_id
        self.goal_chain = set()
        while goal:
            self.goal_chain.add(goal)
            goal = spec.instance(goal).parent

    def near_path(self, mention: str) -> bool:
        return min(mention_gap(self.spec, m, p) for m in (mention,) for p in self.points) <= MENTION_RANGE

    def room(self, cell) -> str:
        return self.rooms(self.spec, cell_point(cell, self.step))

    def noun(self, mention: str) -> str:
        return "doorway" if mention.startswith("doorway:") else self.ref.noun(mention)

    def side(self, mention: str, cell, rotation: int) -> str:
        """" on your left" / " on your right" where a thing lies well to one side of a pose, else ""."""
        x, y = cell_point(cell, self.step)
        if mention.startswith("doorway:"):
            centre = np.asarray(self.doors[mention])
        else:
            lo, hi = self.ref.box(mention)
            centre = (lo[:2] + hi[:2]) / 2
        f = {0: (0, 1), 90: (1, 0), 180: (0, -1), 270: (-1, 0)}[rotation]
        off = centre - np.array([x, y])
        angle = math.degrees(math.atan2(off[0] * f[1] - off[1] * f[0], off[0] * f[0] + off[1] * f[1]))
        if 45 < abs(angle) < 135:
            return " " + self.words.choose(SIDES["right" if angle > 0 else "left"])
        return ""

    def passed(self, cells, rotation: int, used: set[str]) -> tuple[str, str] | None:
        """The landmark (or doorway) a leg's cells pass closest, not the goal or what holds it, not one named
        already: its name and "past ... on your left" words; None if none is within :data:`PASS_RANGE`."""
        best = None
        for lm in [*self.ref.landmarks, *self.doors]:
            if lm in used or lm in self.goal_chain:
                continue
            gaps = [mention_gap(self.spec, lm, cell_point(c, self.step)) for c in cells[1:]]
            k = int(np.argmin(gaps))
            if gaps[k] <= PASS_RANGE and (best is None or gaps[k] < best[0]):
                best = (gaps[k], lm, cells[1 + k])
        if best is None:
            return None
        _, lm, at = best
        return lm, f"the {self.noun(lm)}{self.side(lm, at, rotation)}"

    def door_at(self, cell) -> str | None:
        """The doorway nearest ``cell`` within :data:`DOOR_RANGE`, if any."""
        point = cell_point(cell, self.step)
        near = sorted((math.dist(p, point), d) for d, p in self.doors.items() if math.dist(p, point) <= DOOR_RANGE)
        return near[0][1] if near else None

    def goal_phrase(self) -> tuple[str, list[str]]:
        """The goal by a referring expression that singles it out (placed by what holds it, sometimes), and what
        the phrase names; only things near the path."""
        ep, ref, words = self.episode, self.ref, self.words
        goal = ep.goal_object_id
        viewer = ep.reference_poses[-1]
        phrase = ref.refer(goal, viewer)
        if phrase == ref.the(goal) and get_class(ref.type_of(goal)).kind == "object" and words.chance(0.6):
            place = ref.place(goal)
            if place:
                phrase = f"{phrase} {place[0]} the {words.noun(place[1])}"
        named = self.named_in(phrase, goal)
        if not all(self.near_path(m) for m in named):
            phrase, named = ref.the(goal), [goal]
        return phrase, named

    def named_in(self, phrase: str, goal: str) -> list[str]:
        """What a referring expression of ``goal`` names: the goal, what holds it and landmarks, by their nouns."""
        named = [goal]
        for oid in [*sorted(self.goal_chain - {goal}), *self.ref.landmarks]:
            if oid not in named and f"the {self.ref.noun(oid)}" in phrase.replace(f"the {self.ref.noun(goal)}", ""):
                named.append(oid)
        return named


def _room_word(room_type: str) -> str:
    return display_name(room_type)


def route_instruction(spec: SceneSpec, episode: NavigationEpisode, seed: int, k: int = 0,
                      rooms: RoomLookup = room_at) -> RouteInstruction:
    """An R2R-like step-by-step instruction along ``episode``'s reference path, worded from
    ``numpy.random.default_rng((seed, k))`` (``k``: which of several instructions)."""
    words = Words(np.random.default_rng((seed, k)), episode.goal_room)
    r = _Route(spec, episode, words, rooms)
    used: set[str] = set()
    clauses = []
    rotation = episode.start_rotation
    for turn, cells in _legs(episode):
        rotation = heading(cells[0], cells[1])
        n = len(cells) - 1
        parts = []
        if turn:
            parts.append(words.choose(TURNS[turn]))
        dist = _distance(n)
        move = words.choose(("walk {d}", "go forward {d}", "go straight for {d}", "head forward {d}")
                            if n > 1 or words.chance(0.5) else ("take {d} forward",)).format(d=dist)
        room_from, room_to = r.room(cells[0]), r.room(cells[-1])
        into = ""
        if room_to != room_from:
            change = next(c for c in cells if r.room(c) != room_from)
            door = r.door_at(change)
            if door and door not in used:
                used.add(door)
                into = words.choose((" through the doorway into the {to}", " out of the {fr} through the doorway",
                                     " through the doorway to the {to}"))
            else:
                into = words.choose((" into the {to}", " out of the {fr} into the {to}"))
            into = into.format(to=_room_word(room_to), fr=_room_word(room_from))
        past = r.passed(cells, rotation, used) if words.chance(0.75) else None
        body = move + into
        if past:
            used.add(past[0])
            body += words.choose((" past {p}", ", passing {p}", ", going by {p}")).format(p=past[1])
        parts.append(body)
        clauses.append(" and ".join(parts))
    if episode.goal_object_id is not None:
        phrase, named = r.goal_phrase()
        used.update(named)
        stops = ("stop by {g}", "stop next to {g}", "wait by {g}", "stop when you reach {g}")
        stop = words.choose(stops).format(g=phrase)
    else:
        room = _room_word(episode.goal_room)
        stops = ("stop once you are in the {r}", "stop just inside the {r}", "wait in the {r}")
        stop = words.choose(stops).format(r=room)
    sentences = []
    k = 0
    while k < len(clauses):  # two short legs sometimes make one sentence
        if k + 1 < len(clauses) and words.chance(0.4):
            sentences.append(f"{clauses[k]}, then {clauses[k + 1]}")
            k += 2
        else:
            sentences.append(clauses[k])
            k += 1
    if words.chance(0.5):
        sentences[-1] += f" and {stop}"
    else:
        sentences.append(stop)
    return RouteInstruction("r2r", " ".join(sentence(s) for s in sentences), tuple(sorted(used)))


def goal_description(spec: SceneSpec, episode: NavigationEpisode, seed: int, k: int = 0,
                     rooms: RoomLookup = room_at) -> RouteInstruction:
    """A REVERIE-like description of ``episode``'s goal and the room it is in, worded from
    ``numpy.random.default_rng((seed, k))``. The room is named as somewhere to go only when the
    goal is in another room than the start."""
    words = Words(np.random.default_rng((seed, k, 1)), episode.goal_room)
    r = _Route(spec, episode, words, rooms)
    room = _room_word(episode.goal_room)
    elsewhere = r.room(episode.path[0]) != episode.goal_room
    if episode.goal_object_id is None:
        templates = ("Go to the {r}.", "Walk into the {r}.", "Head to the {r} and wait there.")
        hint = episode.hint_object_id
        if hint and r.near_path(hint) and words.chance(0.5):
            text = words.choose(("Go to the {r}, the room with {h}.", "Find the {r}: {h} is there."))
            return RouteInstruction("reverie", text.format(r=room, h=f"the {r.ref.noun(hint)}"), (hint,))
        return RouteInstruction("reverie", words.choose(templates).format(r=room), ())
    phrase, named = r.goal_phrase()
    if elsewhere:
        templates = ("Go to the {r} and find {g}.", "In the {r}, find {g}.", "Go into the {r} and walk to {g}.",
                     "Find {g} in the {r}.")
    else:
        templates = ("Find {g}.", "Walk over to {g}.", "Go to {g}.", "Go to {g} in this {r}.", "Find {g} in the {r}.")
    return RouteInstruction("reverie", sentence(words.choose(templates).format(r=room, g=phrase)), tuple(named))


def navigation_instructions(spec: SceneSpec, episode: NavigationEpisode, seed: int, count: int = 3,
                            rooms: RoomLookup = room_at) -> dict[str, list[RouteInstruction]]:
    """``count`` instructions of each style (:data:`STYLES`) for one episode, by style."""
    return {"r2r": [route_instruction(spec, episode, seed, k, rooms) for k in range(count)],
            "reverie": [goal_description(spec, episode, seed, k, rooms) for k in range(count)]}
