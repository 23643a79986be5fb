"""Object and fixture classes: affordances, sizes, procedural shapes and materials."""

from moca_sim.catalog.classes import CLASSES, ROOM_TYPES, ObjectClass, classes_in_room, get_class

__all__ = ["CLASSES", "ROOM_TYPES", "ObjectClass", "classes_in_room", "get_class"]
