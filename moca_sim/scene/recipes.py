"""What each room type contains and how it is arranged: one recipe function per room type.

A recipe places the fixtures its room needs for ALFRED's task types (a kitchen's counters with
cabinets and drawers, fridge, microwave, stove, sink, toaster, coffee machine and bin; a
bathroom's toilet, vanity, bathtub and towel holders; ...), then the optional furniture and the
wall items, through :class:`moca_sim.scene.generate.RoomBuilder`. Required fixtures are placed
first, so that a small room drops optional furniture rather than a task-critical fixture.
"""

from __future__ import annotations

from moca_sim.scene.generate import RoomBuilder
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
    for name, size in zip(modules, sizes):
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
        extra = room.place_at_wall("CounterTop", (round(float(room.rng.uniform(1.0, 2.0)), 2), COUNTER_DEPTH, COUNTER_HEIGHT), clear=0.9)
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
    _wall_items(room, {"Window": (0.95, 1.05), "Painting": (1.35, 1.55), "Blinds": (1.0, 1.1), "LightSwitch": (1.15, 1.25)})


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


def bathroom(room: RoomBuilder) -> None:
    """A toilet, a vanity with its sink, a bathtub, towel holders, a bin and a cart."""
    vanity = room.place_at_wall("Sink", (round(float(room.rng.uniform(0.8, 1.0)), 2), COUNTER_DEPTH - 0.08, 0.86), clear=0.7)
    tub = room.place_at_wall("Bathtub", clear=0.55, prefer_corner=True)
    toilet = room.place_at_wall("Toilet", clear=0.6)
    if vanity is not None and room.rng.random() < 0.5:
        room.place_beside(vanity, "CounterTop", side=float(room.rng.choice([-1.0, 1.0])), size=(0.6, COUNTER_DEPTH - 0.08, 0.86), clear=0.7)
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


def _lamps_and_plants(room: RoomBuilder) -> None:
    """A desk lamp and some plants on the tables and dressers of a living room or bedroom."""
    hosts = [f for f in room.fixtures if f.object_type in ("SideTable", "Desk", "Dresser")]
    lamp_hosts = list(room.rng.permutation(len(hosts)))
    for i in lamp_hosts[:2]:
        room.place_on(hosts[int(i)], "DeskLamp")
    plant_hosts = [f for f in room.fixtures if f.object_type in ("SideTable", "Dresser", "Shelf", "TVStand", "CoffeeTable")]
    if plant_hosts:
        room.place_on(plant_hosts[int(room.rng.integers(len(plant_hosts)))], "HousePlant")


def _wall_items(room: RoomBuilder, items: dict[str, tuple[float, float]]) -> None:
    """Hang each wall item once (a second window where there is room)."""
    for name, z_range in items.items():
        room.place_on_wall(name, z_range)
    room.place_on_wall("Window", items.get("Window", (1.0, 1.1)))


#: Fixtures a room of each type must have for its ALFRED task types.
REQUIRED = {
    "Kitchen": {"CounterTop", "Cabinet", "Drawer", "Sink", "SinkBasin", "Faucet", "Stove", "StoveBurner", "StoveKnob",
                "Fridge", "Microwave", "Toaster", "CoffeeMachine", "GarbageCan"},
    "LivingRoom": {"Sofa", "CoffeeTable", "TVStand", "Television", "SideTable", "DeskLamp", "GarbageCan"},
    "Bedroom": {"Bed", "SideTable", "DeskLamp", "Dresser", "Drawer", "Desk", "GarbageCan"},
    "Bathroom": {"Toilet", "Sink", "SinkBasin", "Faucet", "Bathtub", "BathtubBasin", "TowelHolder", "HandTowelHolder",
                 "ToiletPaperHanger", "GarbageCan", "Mirror"},
}

RECIPES = {"Kitchen": kitchen, "LivingRoom": living_room, "Bedroom": bedroom, "Bathroom": bathroom}
