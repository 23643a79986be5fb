"""moca_sim's own facts about each class: what kind of thing it is, its size, where it lives.

ALFRED's tables (``alfred_classes.json``: affordances, receptacle contents, task rooms) are the
other half; :mod:`moca_sim.catalog.classes` joins both into :class:`ObjectClass` records.

Kinds:

- ``object``: a small free body that rests on a surface (pickupable unless ALFRED says not).
- ``appliance``: a static thing that stands on a surface (a microwave on a counter).
- ``fixture``: furniture, an appliance or another thing standing on the floor, placed by the room generator.
- ``part``: mounted in or on a fixture at a place the fixture dictates (a drawer in a dresser).
- ``wall``: mounted on a wall (a window, a towel holder).
- ``door``: a hinged leaf in a house's door way between two rooms (:data:`HOUSE_CLASSES`), placed by the
  house generator, never by a room's recipe.

ALFRED lists seven classes with no affordance at all (no receptacle takes them, none opens or
toggles): boots, curtains, a hamper's lid, a paper towel roll on its holder, a scrub brush, a
shower door and a teddy bear. They are scenery here, kinds that stay put, so nothing can be done
to them, as in ALFRED's tasks.

Sizes are full extents (width, depth, height) in metres, lower and upper bound; rooms are the
room types a class appears in (K Kitchen, L LivingRoom, B Bedroom, T Bathroom).
"""

from __future__ import annotations

ROOM_CODES = {"K": "Kitchen", "L": "LivingRoom", "B": "Bedroom", "T": "Bathroom"}

# name: (kind, (w, d, h) low, (w, d, h) high, rooms)
CLASS_TABLE: dict[str, tuple[str, tuple, tuple, str]] = {
    # --- food and kitchenware -------------------------------------------------------------
    "Apple": ("object", (0.07, 0.07, 0.07), (0.09, 0.09, 0.09), "K"),
    "AppleSliced": ("object", (0.07, 0.016, 0.07), (0.09, 0.02, 0.09), "K"),
    "Bread": ("object", (0.11, 0.24, 0.10), (0.14, 0.30, 0.13), "K"),
    "BreadSliced": ("object", (0.11, 0.02, 0.10), (0.14, 0.025, 0.13), "K"),
    "Egg": ("object", (0.045, 0.045, 0.06), (0.05, 0.05, 0.065), "K"),
    "EggCracked": ("object", (0.07, 0.07, 0.012), (0.09, 0.09, 0.016), "K"),
    "Lettuce": ("object", (0.14, 0.14, 0.13), (0.18, 0.18, 0.16), "K"),
    "LettuceSliced": ("object", (0.14, 0.02, 0.13), (0.18, 0.025, 0.16), "K"),
    "Potato": ("object", (0.07, 0.10, 0.06), (0.08, 0.13, 0.07), "K"),
    "PotatoSliced": ("object", (0.07, 0.012, 0.06), (0.08, 0.016, 0.07), "K"),
    "Tomato": ("object", (0.07, 0.07, 0.06), (0.09, 0.09, 0.075), "K"),
    "TomatoSliced": ("object", (0.07, 0.012, 0.06), (0.09, 0.016, 0.075), "K"),
    "Bowl": ("object", (0.14, 0.14, 0.06), (0.20, 0.20, 0.09), "KL"),
    "Cup": ("object", (0.07, 0.07, 0.09), (0.085, 0.085, 0.12), "K"),
    "Mug": ("object", (0.11, 0.08, 0.09), (0.13, 0.095, 0.11), "KLB"),
    "Plate": ("object", (0.22, 0.22, 0.02), (0.28, 0.28, 0.03), "KL"),
    "Pan": ("object", (0.45, 0.26, 0.06), (0.52, 0.30, 0.08), "K"),
    "Pot": ("object", (0.32, 0.22, 0.13), (0.38, 0.26, 0.18), "K"),
    "Kettle": ("object", (0.20, 0.15, 0.20), (0.24, 0.18, 0.25), "K"),
    "Knife": ("object", (0.025, 0.26, 0.02), (0.03, 0.32, 0.025), "K"),
    "ButterKnife": ("object", (0.02, 0.20, 0.012), (0.025, 0.23, 0.015), "K"),
    "Fork": ("object", (0.025, 0.18, 0.012), (0.03, 0.21, 0.015), "K"),
    "Spoon": ("object", (0.035, 0.17, 0.015), (0.04, 0.20, 0.02), "K"),
    "Ladle": ("object", (0.08, 0.30, 0.05), (0.09, 0.34, 0.06), "K"),
    "Spatula": ("object", (0.07, 0.30, 0.02), (0.08, 0.34, 0.025), "K"),
    "SaltShaker": ("object", (0.04, 0.04, 0.09), (0.05, 0.05, 0.11), "K"),
    "PepperShaker": ("object", (0.04, 0.04, 0.09), (0.05, 0.05, 0.11), "K"),
    "DishSponge": ("object", (0.07, 0.10, 0.03), (0.08, 0.12, 0.04), "KT"),
    "WineBottle": ("object", (0.075, 0.075, 0.28), (0.085, 0.085, 0.32), "K"),
    "Glassbottle": ("object", (0.065, 0.065, 0.22), (0.075, 0.075, 0.27), "K"),
    "PaperTowel": ("object", (0.11, 0.11, 0.24), (0.12, 0.12, 0.28), "K"),
    # --- household things -----------------------------------------------------------------
    "AlarmClock": ("object", (0.10, 0.06, 0.09), (0.14, 0.08, 0.12), "LB"),
    "BaseballBat": ("object", (0.07, 0.80, 0.07), (0.075, 0.86, 0.075), "B"),
    "BasketBall": ("object", (0.24, 0.24, 0.24), (0.245, 0.245, 0.245), "LB"),
    "Book": ("object", (0.15, 0.21, 0.025), (0.19, 0.26, 0.05), "LB"),
    "Box": ("object", (0.28, 0.22, 0.18), (0.40, 0.30, 0.25), "LB"),
    "CD": ("object", (0.12, 0.12, 0.004), (0.12, 0.12, 0.004), "LB"),
    "Candle": ("object", (0.06, 0.06, 0.10), (0.08, 0.08, 0.16), "LT"),
    "CellPhone": ("object", (0.07, 0.145, 0.009), (0.078, 0.16, 0.01), "LB"),
    "Cloth": ("object", (0.25, 0.25, 0.012), (0.32, 0.32, 0.018), "BT"),
    "CreditCard": ("object", (0.054, 0.086, 0.004), (0.054, 0.086, 0.004), "LB"),
    "KeyChain": ("object", (0.05, 0.08, 0.012), (0.06, 0.10, 0.015), "LB"),
    "Laptop": ("object", (0.32, 0.22, 0.025), (0.38, 0.26, 0.03), "LB"),
    "Newspaper": ("object", (0.28, 0.38, 0.012), (0.30, 0.42, 0.018), "L"),
    "Pen": ("object", (0.012, 0.14, 0.012), (0.014, 0.15, 0.014), "B"),
    "Pencil": ("object", (0.008, 0.17, 0.008), (0.009, 0.19, 0.009), "B"),
    "Pillow": ("object", (0.45, 0.35, 0.12), (0.55, 0.42, 0.16), "LB"),
    "RemoteControl": ("object", (0.045, 0.17, 0.02), (0.055, 0.21, 0.025), "L"),
    "Statue": ("object", (0.09, 0.09, 0.18), (0.12, 0.12, 0.26), "L"),
    "TennisRacket": ("object", (0.27, 0.68, 0.03), (0.29, 0.70, 0.035), "B"),
    "TissueBox": ("object", (0.22, 0.11, 0.09), (0.25, 0.13, 0.11), "LT"),
    "Vase": ("object", (0.10, 0.10, 0.18), (0.14, 0.14, 0.28), "L"),
    "Watch": ("object", (0.04, 0.09, 0.012), (0.045, 0.10, 0.015), "LB"),
    "WateringCan": ("object", (0.30, 0.13, 0.22), (0.36, 0.16, 0.26), "L"),
    # --- bathroom things ------------------------------------------------------------------
    "HandTowel": ("object", (0.30, 0.03, 0.45), (0.36, 0.04, 0.55), "T"),
    "Towel": ("object", (0.50, 0.04, 0.70), (0.60, 0.05, 0.80), "T"),
    "Plunger": ("object", (0.13, 0.13, 0.45), (0.15, 0.15, 0.52), "T"),
    "SoapBar": ("object", (0.06, 0.09, 0.025), (0.07, 0.10, 0.03), "T"),
    "SoapBottle": ("object", (0.07, 0.07, 0.17), (0.08, 0.08, 0.21), "KT"),
    "SprayBottle": ("object", (0.08, 0.06, 0.24), (0.09, 0.07, 0.28), "T"),
    "ToiletPaper": ("object", (0.11, 0.11, 0.10), (0.12, 0.12, 0.11), "T"),
    "ToiletPaperRoll": ("object", (0.045, 0.045, 0.10), (0.05, 0.05, 0.11), "T"),
    # --- things that stand on surfaces but stay put -----------------------------------------
    "Microwave": ("appliance", (0.48, 0.36, 0.28), (0.55, 0.40, 0.32), "K"),
    "Toaster": ("appliance", (0.26, 0.16, 0.18), (0.30, 0.19, 0.21), "K"),
    "CoffeeMachine": ("appliance", (0.22, 0.28, 0.34), (0.26, 0.32, 0.40), "K"),
    "Television": ("appliance", (0.90, 0.18, 0.58), (1.10, 0.22, 0.70), "L"),
    "DeskLamp": ("appliance", (0.20, 0.20, 0.40), (0.25, 0.25, 0.50), "LB"),
    "HousePlant": ("appliance", (0.22, 0.22, 0.35), (0.30, 0.30, 0.50), "LB"),
    "TeddyBear": ("appliance", (0.16, 0.10, 0.20), (0.24, 0.12, 0.28), "B"),
    # --- furniture and appliances on the floor ----------------------------------------------
    "CounterTop": ("fixture", (0.60, 0.62, 0.90), (3.00, 0.66, 0.93), "KT"),
    "Fridge": ("fixture", (0.70, 0.70, 1.75), (0.80, 0.75, 1.90), "K"),
    "Stove": ("fixture", (0.60, 0.62, 0.90), (0.76, 0.66, 0.93), "K"),
    "Sink": ("fixture", (0.80, 0.62, 0.90), (1.00, 0.66, 0.93), "KT"),
    "DiningTable": ("fixture", (1.00, 0.80, 0.74), (1.60, 1.00, 0.78), "KL"),
    "Chair": ("fixture", (0.42, 0.45, 0.85), (0.48, 0.52, 0.95), "KLB"),
    "GarbageCan": ("fixture", (0.28, 0.28, 0.38), (0.36, 0.36, 0.50), "KLBT"),
    "Shelf": ("fixture", (0.60, 0.30, 1.20), (1.00, 0.36, 1.80), "KLBT"),
    "Sofa": ("fixture", (1.70, 0.85, 0.80), (2.10, 0.95, 0.90), "L"),
    "ArmChair": ("fixture", (0.75, 0.80, 0.80), (0.90, 0.90, 0.90), "LB"),
    "CoffeeTable": ("fixture", (0.90, 0.50, 0.40), (1.20, 0.65, 0.46), "L"),
    "SideTable": ("fixture", (0.45, 0.40, 0.55), (0.55, 0.48, 0.65), "LB"),
    "TVStand": ("fixture", (1.10, 0.40, 0.45), (1.50, 0.48, 0.55), "L"),
    "Ottoman": ("fixture", (0.50, 0.50, 0.40), (0.65, 0.65, 0.45), "L"),
    "FloorLamp": ("fixture", (0.35, 0.35, 1.50), (0.42, 0.42, 1.70), "LB"),
    "Dresser": ("fixture", (0.90, 0.45, 0.80), (1.30, 0.52, 0.95), "LB"),
    "Bed": ("fixture", (1.40, 1.95, 0.55), (1.70, 2.10, 0.65), "B"),
    "Desk": ("fixture", (1.10, 0.55, 0.74), (1.40, 0.68, 0.78), "B"),
    "Safe": ("fixture", (0.40, 0.40, 0.40), (0.48, 0.46, 0.50), "LB"),
    "LaundryHamper": ("fixture", (0.40, 0.40, 0.55), (0.48, 0.48, 0.65), "B"),
    "Cart": ("fixture", (0.45, 0.35, 0.80), (0.55, 0.42, 0.90), "T"),
    "Toilet": ("fixture", (0.38, 0.68, 0.78), (0.42, 0.74, 0.82), "T"),
    "Bathtub": ("fixture", (1.50, 0.72, 0.55), (1.70, 0.80, 0.60), "T"),
    "Footstool": ("fixture", (0.35, 0.30, 0.22), (0.42, 0.35, 0.26), "T"),
    "Boots": ("fixture", (0.22, 0.26, 0.30), (0.28, 0.32, 0.45), "LB"),
    "ScrubBrush": ("fixture", (0.10, 0.10, 0.36), (0.13, 0.13, 0.42), "T"),
    # --- parts mounted in or on fixtures ----------------------------------------------------
    "Cabinet": ("part", (0.40, 0.55, 0.60), (0.60, 0.58, 0.75), "KLT"),
    "Drawer": ("part", (0.40, 0.50, 0.14), (0.60, 0.55, 0.20), "KLBT"),
    "SinkBasin": ("part", (0.45, 0.38, 0.18), (0.60, 0.42, 0.22), "KT"),
    "Faucet": ("part", (0.06, 0.20, 0.28), (0.08, 0.24, 0.32), "KT"),
    "StoveBurner": ("part", (0.20, 0.20, 0.02), (0.22, 0.22, 0.02), "K"),
    "StoveKnob": ("part", (0.045, 0.03, 0.045), (0.05, 0.035, 0.05), "K"),
    "BathtubBasin": ("part", (1.30, 0.55, 0.40), (1.50, 0.62, 0.45), "T"),
    "LaundryHamperLid": ("part", (0.40, 0.03, 0.40), (0.48, 0.04, 0.48), "B"),
    # --- wall mounted ---------------------------------------------------------------------
    "Window": ("wall", (0.90, 0.08, 1.00), (1.40, 0.10, 1.30), "KLBT"),
    "Painting": ("wall", (0.50, 0.03, 0.40), (0.90, 0.04, 0.70), "LB"),
    "Poster": ("wall", (0.40, 0.01, 0.55), (0.55, 0.01, 0.75), "B"),
    "Mirror": ("wall", (0.50, 0.02, 0.70), (0.70, 0.03, 0.90), "BT"),
    "LightSwitch": ("wall", (0.08, 0.02, 0.12), (0.08, 0.02, 0.12), "KLBT"),
    "TowelHolder": ("wall", (0.68, 0.08, 0.04), (0.76, 0.10, 0.05), "T"),
    "HandTowelHolder": ("wall", (0.42, 0.08, 0.05), (0.48, 0.10, 0.06), "T"),
    "ToiletPaperHanger": ("wall", (0.16, 0.10, 0.06), (0.18, 0.12, 0.07), "T"),
    "ShowerGlass": ("wall", (0.02, 0.72, 1.20), (0.02, 0.80, 1.30), "T"),
    "Blinds": ("wall", (0.90, 0.03, 1.00), (1.40, 0.04, 1.30), "LB"),
    "Curtains": ("wall", (1.00, 0.08, 1.05), (1.60, 0.12, 1.25), "LB"),
    "PaperTowelRoll": ("wall", (0.28, 0.14, 0.15), (0.32, 0.16, 0.17), "KT"),
    "ShowerDoor": ("wall", (0.03, 0.66, 1.20), (0.04, 0.76, 1.40), "T"),
    # --- house-only classes (HOUSE_CLASSES): in no ALFRED room type --------------------------
    # a door: its size is its door way's (the opening's width, the passage's depth through both walls, the
    # opening's height); the leaf inside is thinner (moca_sim.catalog.shapes.doors)
    "Door": ("door", (0.80, 0.20, 2.00), (1.00, 0.30, 2.20), ""),
}

#: Classes that only a house has, in the order they were added (never sorted in among the others): a door in
#: a door way. They are no ALFRED class and appear in no room type; ``alfred_classes.json`` stays ALFRED's own
#: tables, so their affordances are kept here (:data:`EXTRA_OPENABLE`). Class indices
#: (``moca_sim.data.datasets.CLASS_VOCAB``) put them after the sorted classes of rooms, so that adding one
#: leaves the index of every earlier class, and every model trained on them, as it was.
HOUSE_CLASSES: tuple[str, ...] = ("Door",)

#: Openable classes beyond ALFRED's ``openable_classes``: a house's door (not pickupable, no receptacle).
EXTRA_OPENABLE = frozenset({"Door"})

#: Classes that start some episodes dirty (ALFRED's ``isDirty`` objects among the cleanables).
DIRTYABLE = frozenset({"Bowl", "Cup", "Mug", "Pan", "Plate", "Pot", "Cloth"})

#: Toggleable classes beyond ALFRED's two lamps: the appliances and switches the rules use.
EXTRA_TOGGLEABLE = frozenset(
    {"Microwave", "Toaster", "CoffeeMachine", "Television", "Faucet", "StoveKnob", "LightSwitch", "Laptop"}
)

#: What each sliceable class becomes when sliced (ALFRED's ``sliced_parent`` inverted, plus the egg).
SLICED_FORM = {
    "Apple": "AppleSliced",
    "Bread": "BreadSliced",
    "Lettuce": "LettuceSliced",
    "Potato": "PotatoSliced",
    "Tomato": "TomatoSliced",
    "Egg": "EggCracked",
}

#: Toggleable classes that light the room when on: the builder gives each a bulb.
LIGHT_SOURCES = frozenset({"DeskLamp", "FloorLamp"})

#: Food that cooks when heated (and darkens): ALFRED's heatable food, whole and sliced.
COOKABLE = frozenset({"Apple", "AppleSliced", "Bread", "BreadSliced", "Egg", "EggCracked", "Potato", "PotatoSliced",
                      "Tomato", "TomatoSliced"})
