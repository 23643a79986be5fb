"""What each room type contains and how it is arranged: one recipe function per room type.

A recipe places the fixtures its room needs for ALFRED's task types (a kitchen's counters with
cabinets and drawers, fridge, microwave, stove, sink, toaster, coffee machine and bin; a
bathroom's toilet, vanity, bathtub and towel holders; ...), then the optional furniture and the
wall items, through :class:`moca_sim.scene.generate.RoomBuilder`. Required fixtures are placed
first, so that a small room drops optional furniture rather than a task-critical fixture.

Last come the things ALFRED lists with no affordance (boots, curtains, a hamper's lid, a paper
towel roll, a scrub brush, a shower door, a teddy bear), drawn from a stream of their own
(:func:`_scenery_stream`) and put only where they take no floor the agent could stand on: the
rest of a room is what it was without them, instance for instance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from moca_sim.catalog.shapes.furniture import BATHTUB_RIM
from moca_sim.scene.generate import RoomBuilder
from moca_sim.scene.geometry import Rect, footprint, to_world
from moca_sim.scene.navgrid import AGENT_RADIUS, build_nav_grid
from moca_sim.scene.spec import Instance

COUNTER_DEPTH = 0.64
COUNTER_HEIGHT = 0.91


def _counter_run(room: RoomBuilder, modules: list[str]) -> list[Instance]:
    """Stand a run of counter modules side by side along the wall with the most free length."""
    widths = {"Fridge": 0.76, "Stove": 0.76, "Sink": 0.9}
    sizes = []
    for name in modules:
        if name == "Fridge":
            sizes.append(room.size_of("Fridge"))
        else:
            w = widths.get(name, round(float(room.rng.uniform(0.6, 1.4)), 2))
            sizes.append((w, COUNTER_DEPTH, COUNTER_HEIGHT))
    while sizes:
        total = sum(s[0] for s in sizes) + 0.01 * (len(sizes) - 1)
        depth = max(s[1] for s in sizes)
        spots = room.plan.wall_spots(total, depth, 0.9)
        if spots:
            break
        drop = _droppable(modules)
        if drop is None:
            return []
        del modules[drop], sizes[drop]
    spot = room.pick(spots)
    room.plan.take(spot, max(s[2] for s in sizes))
    side = room.shell.sides[spot.side]
    placed, a = [], spot.span[0]
    for name, size in zip(modules, sizes, strict=True):
        # every module's back stands against the wall, whatever its depth
        cx, cy = side.point(a + size[0] / 2, 0.02 + size[1] / 2)
        placed.append(room.add(name, (cx, cy, 0.0), spot.yaw, size))
        a += size[0] + 0.01
    return placed


def _droppable(modules: list[str]) -> int | None:
    """The index of the module to drop when a run is too long: spare counters first."""
    counters = [i for i, m in enumerate(modules) if m == "CounterTop"]
    if len(counters) > 1:
        return counters[-1]
    return None


def kitchen(room: RoomBuilder) -> None:
    """Counters with cabinets and drawers, sink, stove, fridge, appliances, bin, table."""
    modules = ["Fridge", "CounterTop", "Sink", "CounterTop", "Stove", "CounterTop"]
    if room.rng.random() < 0.5:
        modules = modules[::-1]
    run = _counter_run(room, modules)
    counters = [m for m in run if m.object_type == "CounterTop"]
    if room.rng.random() < 0.7:
        width = round(float(room.rng.uniform(1.0, 2.0)), 2)
        extra = room.place_at_wall("CounterTop", (width, COUNTER_DEPTH, COUNTER_HEIGHT), clear=0.9)
        if extra is not None:
            counters.append(extra)
    for appliance in ("Microwave", "CoffeeMachine", "Toaster"):
        margin = 0.12 if appliance == "Microwave" else 0.0  # its door swings out sideways
        for host in room.rng.permutation(len(counters)):
            if room.place_on(counters[int(host)], appliance, side_margin=margin) is not None:
                break
    room.place_at_wall("GarbageCan", clear=0.4, prefer_corner=True)
    table = room.place_free("DiningTable", margin=0.8) if room.rng.random() < 0.6 else None
    if table is not None:
        _chairs(room, table)
    if room.rng.random() < 0.5:
        room.place_at_wall("Shelf", clear=0.6)
    _wall_items(room, {"Window": (0.95, 1.05), "LightSwitch": (1.15, 1.25)})
    with _scenery_stream(room):
        if room.rng.random() < 0.8:
            room.place_on_wall("PaperTowelRoll", (1.3, 1.45))


def _chairs(room: RoomBuilder, table: Instance) -> None:
    """Set one or two chairs at a table's long sides, facing it."""
    for behind in (False, True)[: int(room.rng.integers(1, 3))]:
        room.place_in_front(table, "Chair", gap=0.03, behind=behind)


def living_room(room: RoomBuilder) -> None:
    """A sofa facing a TV on its stand, a coffee table, seats, tables, storage and lamps."""
    sofa = room.place_at_wall("Sofa", clear=1.3)
    if sofa is not None:
        room.place_in_front(sofa, "CoffeeTable", gap=0.4)
        room.place_beside(sofa, "SideTable", side=float(room.rng.choice([-1.0, 1.0])))
    stand = room.place_at_wall("TVStand", clear=1.0)
    if stand is not None:
        room.place_on(stand, "Television")
    for name, clear in (("ArmChair", 0.7), ("Shelf", 0.6), ("Dresser", 0.7), ("SideTable", 0.6), ("GarbageCan", 0.4)):
        room.place_at_wall(name, clear=clear, prefer_corner=name in ("GarbageCan", "Shelf"))
    room.place_at_wall("FloorLamp", clear=0.3, prefer_corner=True)
    if room.rng.random() < 0.5:
        room.place_free("Ottoman", margin=0.6)
    if room.rng.random() < 0.6:
        room.place_at_wall("Safe", clear=0.6)
    if room.rng.random() < 0.5:
        table = room.place_free("DiningTable", margin=0.8)
        if table is not None:
            _chairs(room, table)
    _lamps_and_plants(room)
    _wall_items(room, {"Window": (0.95, 1.05), "Painting": (1.35, 1.55), "Blinds": (1.0, 1.1),
                       "LightSwitch": (1.15, 1.25)})
    with _scenery_stream(room):
        if room.rng.random() < 0.6:
            _on_the_floor(room, "Boots")
        if room.rng.random() < 0.7:
            room.place_on_wall("Curtains", CURTAINS_Z)


def bedroom(room: RoomBuilder) -> None:
    """A bed with bedside tables, a dresser, a desk with a chair, storage and a hamper."""
    bed = room.place_at_wall("Bed", clear=0.6)
    if bed is not None:
        for side in (-1.0, 1.0):
            room.place_beside(bed, "SideTable", side=side)
    room.place_at_wall("Dresser", clear=0.7)
    desk = room.place_at_wall("Desk", clear=0.9)
    if desk is not None:
        room.place_in_front(desk, "Chair", gap=0.5)  # pulled out, clear of the drawers
    for name, clear in (("Shelf", 0.6), ("LaundryHamper", 0.4), ("GarbageCan", 0.4), ("ArmChair", 0.6)):
        room.place_at_wall(name, clear=clear, prefer_corner=name != "ArmChair")
    if room.rng.random() < 0.6:
        room.place_at_wall("Safe", clear=0.6)
    if room.rng.random() < 0.5:
        room.place_at_wall("FloorLamp", clear=0.3, prefer_corner=True)
    _lamps_and_plants(room)
    _wall_items(room, {"Window": (0.95, 1.05), "Blinds": (1.0, 1.1), "Mirror": (1.0, 1.2), "Painting": (1.35, 1.55),
                       "Poster": (1.3, 1.5), "LightSwitch": (1.15, 1.25)})
    with _scenery_stream(room):
        if room.rng.random() < 0.8:
            _hamper_lid(room)
        if bed is not None and room.rng.random() < 0.6:
            _teddy_bear(room, bed)
        if room.rng.random() < 0.6:
            _on_the_floor(room, "Boots")
        if room.rng.random() < 0.6:
            room.place_on_wall("Curtains", CURTAINS_Z)


def bathroom(room: RoomBuilder) -> None:
    """A toilet, a vanity with its sink, a bathtub, towel holders, a bin and a cart."""
    width = round(float(room.rng.uniform(0.8, 1.0)), 2)
    vanity = room.place_at_wall("Sink", (width, COUNTER_DEPTH - 0.08, 0.86), clear=0.7)
    tub = room.place_at_wall("Bathtub", clear=0.55, prefer_corner=True)
    toilet = room.place_at_wall("Toilet", clear=0.6)
    if vanity is not None and room.rng.random() < 0.5:
        room.place_beside(vanity, "CounterTop", side=float(room.rng.choice([-1.0, 1.0])),
                          size=(0.6, COUNTER_DEPTH - 0.08, 0.86), clear=0.7)
    room.place_at_wall("GarbageCan", clear=0.4, prefer_corner=True)
    if room.rng.random() < 0.6:
        room.place_at_wall("Cart", clear=0.5)
    if room.rng.random() < 0.3:
        room.place_at_wall("Footstool", clear=0.3)
    if room.rng.random() < 0.4:
        room.place_at_wall("Shelf", size=(0.6, 0.3, 1.4), clear=0.6)
    if tub is not None:
        room.place_on_wall("TowelHolder", (1.05, 1.2), sides=[room.wall_side(tub)], below=0.85)
    room.place_on_wall("TowelHolder", (1.05, 1.2), below=0.85)
    if vanity is not None:
        room.place_on_wall("Mirror", (1.15, 1.25), sides=[room.wall_side(vanity)])
        room.place_on_wall("HandTowelHolder", (1.1, 1.2), sides=[room.wall_side(vanity)], below=0.6)
    room.place_on_wall("HandTowelHolder", (1.1, 1.2), below=0.6)
    if toilet is not None:
        room.place_on_wall("ToiletPaperHanger", (0.65, 0.75), sides=[room.wall_side(toilet)])
    room.place_on_wall("ToiletPaperHanger", (0.65, 0.75))
    _wall_items(room, {"Window": (1.2, 1.3), "LightSwitch": (1.15, 1.25)})
    with _scenery_stream(room):
        if tub is not None and room.rng.random() < 0.6:
            _shower_door(room, tub)
        if room.rng.random() < 0.7:
            _on_the_floor(room, "ScrubBrush", near=toilet)
        if room.rng.random() < 0.4:
            room.place_on_wall("PaperTowelRoll", (1.1, 1.3))


def _lamps_and_plants(room: RoomBuilder) -> None:
    """A desk lamp and some plants on the tables and dressers of a living room or bedroom."""
    hosts = [f for f in room.fixtures if f.object_type in ("SideTable", "Desk", "Dresser")]
    lamp_hosts = list(room.rng.permutation(len(hosts)))
    for i in lamp_hosts[:2]:
        room.place_on(hosts[int(i)], "DeskLamp")
    plant_hosts = [f for f in room.fixtures
                   if f.object_type in ("SideTable", "Dresser", "Shelf", "TVStand", "CoffeeTable")]
    if plant_hosts:
        room.place_on(plant_hosts[int(room.rng.integers(len(plant_hosts)))], "HousePlant")


def _wall_items(room: RoomBuilder, items: dict[str, tuple[float, float]]) -> None:
    """Hang each wall item once (a second window where there is room)."""
    for name, z_range in items.items():
        room.place_on_wall(name, z_range)
    room.place_on_wall("Window", items.get("Window", (1.0, 1.1)))


#: Heights of the bottom of curtains: clear of the tallest headboard and dresser below them.
CURTAINS_Z = (1.15, 1.2)


@contextmanager
def _scenery_stream(room: RoomBuilder) -> Iterator[None]:
    """Let the room draw from a child of its generator (``Generator.spawn``) while scenery is placed:
    the parent's draws, and with them every other instance of the room, stay what they were."""
    main = room.rng
    room.rng = main.spawn(1)[0]
    try:
        yield
    finally:
        room.rng = main


def _gap(a: Rect, b: Rect) -> float:
    """The distance between two floor-plan rectangles (0 where they touch or overlap)."""
    return float(np.hypot(max(a.x0 - b.x1, b.x0 - a.x1, 0.0), max(a.y0 - b.y1, b.y0 - a.y1, 0.0)))


def _takes_standing_room(rect: Rect, points: np.ndarray) -> bool:
    """Whether a floor footprint comes within the agent's radius of a standable grid position."""
    if not len(points):
        return False
    dx = np.maximum(np.maximum(rect.x0 - points[:, 0], points[:, 0] - rect.x1), 0.0)
    dy = np.maximum(np.maximum(rect.y0 - points[:, 1], points[:, 1] - rect.y1), 0.0)
    return bool((np.hypot(dx, dy) < AGENT_RADIUS).any())


def _on_the_floor(room: RoomBuilder, object_type: str, near: Instance | None = None) -> Instance | None:
    """Stand scenery against a wall where it takes no standable floor (beside ``near`` if it can be)."""
    size = room.size_of(object_type)
    points = build_nav_grid(room.spec(0, "seen")).points
    spots = [s for s in room.plan.wall_spots(size[0], size[1], 0.0) if not _takes_standing_room(s.footprint, points)]
    if near is not None:
        close = footprint(near.pos, near.yaw, near.size)
        spots = [s for s in spots if _gap(s.footprint, close) < 0.15] or spots
    spot = room.pick(spots)
    if spot is None:
        return None
    room.plan.take(spot, size[2])
    return room.add(object_type, spot.pos, spot.yaw, size)


def _wall_clear(room: RoomBuilder, fixture: Instance, top: float) -> bool:
    """Whether no wall item hangs lower than ``top`` over the wall span a fixture stands at."""
    spot = room.spots.get(fixture.object_id)
    if spot is None or spot.span is None:
        return False
    a0, a1 = spot.span
    return not any(u0 < a1 and a0 < u1 and h0 < top for u0, u1, h0, _ in room.plan.wall_spans.get(spot.side, []))


def _stands_over(room: RoomBuilder, inst: Instance) -> None:
    """Record that ``inst`` stands up to its top over its footprint, so that wall items hung later clear it."""
    room.plan.taken.append(footprint(inst.pos, inst.yaw, inst.size))
    room.plan.heights.append(inst.pos[2] + inst.size[2])


def _hamper_lid(room: RoomBuilder) -> None:
    """Prop a lid open upright at the back of the laundry hamper's rim, in the hamper's own materials."""
    hamper = next((f for f in room.fixtures if f.object_type == "LaundryHamper"), None)
    if hamper is None:
        return
    dia = min(hamper.size[:2])  # the basket is round (see ``furniture.laundry_hamper``)
    size = (dia, room.size_of("LaundryHamperLid")[1], dia)
    if not _wall_clear(room, hamper, hamper.size[2] + dia):
        return
    lid = room.add("LaundryHamperLid", to_world(hamper.pos, hamper.yaw, (0.0, -dia / 2 + size[1] / 2, hamper.size[2])),
                   hamper.yaw, size, parent=hamper.object_id)
    room.fixtures[room.fixtures.index(lid)] = lid = dataclasses.replace(lid, style=dict(hamper.style))
    _stands_over(room, lid)


def _teddy_bear(room: RoomBuilder, bed: Instance) -> None:
    """Sit a teddy bear on the bed against its headboard, behind the surface where things are spread."""
    (surface,) = room.shape(bed).surfaces
    size = room.size_of("TeddyBear")
    y = surface.center[1] - surface.half[1] - size[1] / 2 - 0.005
    x = float(room.rng.uniform(-1.0, 1.0)) * (surface.half[0] - size[0] / 2)
    pos = to_world(bed.pos, bed.yaw, (x, y, surface.center[2] + 0.002))
    room.add("TeddyBear", pos, bed.yaw, size, parent=bed.object_id)


def _shower_door(room: RoomBuilder, tub: Instance) -> None:
    """Stand a glass door on the rim of the bathtub's end that is open to the room (not its screen's end)."""
    w, d, h = tub.size
    screen = next((f for f in room.fixtures if f.object_type == "ShowerGlass" and f.parent == tub.object_id), None)
    if screen is None:
        ends = [float(room.rng.choice([-1.0, 1.0]))]
        ends.append(-ends[0])
    else:  # the side of the screen, in the tub's frame
        offset = np.asarray(screen.pos[:2]) - np.asarray(tub.pos[:2])
        angle = np.radians(tub.yaw)
        ends = [-float(np.sign(offset @ np.array([np.cos(angle), np.sin(angle)])))]
    drawn = room.size_of("ShowerDoor")
    size = (drawn[0], d - 0.04, drawn[2])  # across the tub, as its screen is
    if not _wall_clear(room, tub, h + size[2]):
        return
    for sx in ends:
        beyond = footprint(to_world(tub.pos, tub.yaw, (sx * (w / 2 + 0.1), 0.0, 0.0)), tub.yaw, (0.2, d, 0.0))
        if room.shell.inside(beyond):
            pos = to_world(tub.pos, tub.yaw, (sx * (w / 2 - BATHTUB_RIM / 2), 0.0, h))
            door = room.add("ShowerDoor", pos, tub.yaw, size, parent=tub.object_id)
            _stands_over(room, door)
            return


def hallway(room: RoomBuilder) -> None:
    """A house's hallway: its floor kept free to walk; paintings, light switches and a window on its walls."""
    for name, z_range in (("Painting", (1.35, 1.55)), ("LightSwitch", (1.15, 1.25)), ("Painting", (1.35, 1.55)),
                          ("Window", (0.95, 1.05)), ("LightSwitch", (1.15, 1.25)), ("Painting", (1.35, 1.55))):
        room.place_on_wall(name, z_range)


#: Fixtures a room of each type must have for its ALFRED task types.
REQUIRED = {
    "Kitchen": {"CounterTop", "Cabinet", "Drawer", "Sink", "SinkBasin", "Faucet", "Stove", "StoveBurner", "StoveKnob",
                "Fridge", "Microwave", "Toaster", "CoffeeMachine", "GarbageCan"},
    "LivingRoom": {"Sofa", "CoffeeTable", "TVStand", "Television", "SideTable", "DeskLamp", "GarbageCan"},
    "Bedroom": {"Bed", "SideTable", "DeskLamp", "Dresser", "Drawer", "Desk", "GarbageCan"},
    "Bathroom": {"Toilet", "Sink", "SinkBasin", "Faucet", "Bathtub", "BathtubBasin", "TowelHolder", "HandTowelHolder",
                 "ToiletPaperHanger", "GarbageCan", "Mirror"},
}

RECIPES = {"Kitchen": kitchen, "LivingRoom": living_room, "Bedroom": bedroom, "Bathroom": bathroom, "Hallway": hallway}
