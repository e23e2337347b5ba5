"""Records kept as one flat array, with named fields that are views into it.

The servo loop's per-step records (rig.physics.RigState, rig.actuators.DriveTelemetry)
hold their numbers in one array, so a step's record is copied with one slice; each named
field reads and writes its part of that array.
"""

from __future__ import annotations

from operator import attrgetter

__all__ = ["row_field"]


def row_field(array_attribute: str, where: slice, doc: str) -> property:
    """A property that is ``getattr(record, array_attribute)[where]``: read as a view,
    assigned in place."""
    array_of = attrgetter(array_attribute)

    def get(record: object):
        return array_of(record)[where]

    def set_(record: object, value) -> None:
        array_of(record)[where] = value

    return property(get, set_, doc=doc)
