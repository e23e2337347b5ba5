"""The devices' rigid bodies on the tool: one payload the rig carries in every mode.

A device states the mass it carries rigidly on the hand, its centre of mass and its
inertia about that centre (rig.devices.Device). The payload is all of them together as
one rigid body in the platform (tool) frame: a ``payload`` link welded to the tool in the
PyBullet model, part of the servo-space inertia the drives use and of the statics
(rig.dynamics). Bodies a device adds itself (a tuned absorber's moving mass) are not part
of it: they ride on their own springs.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from rig.inertia import BodyInertia

__all__ = ["combine_bodies", "device_body", "device_payload"]


def device_body(device: object) -> BodyInertia:
    """A device's rigid body in the tool frame: mass (kg), centre of mass (m; the
    device's ``centre_of_mass``, or its mount when it states none) and inertia about it."""
    centre = getattr(device, "centre_of_mass", None)
    if centre is None:
        centre = getattr(device, "mount_position", np.zeros(3))
    return BodyInertia(float(getattr(device, "mass", 0.0)), np.asarray(centre, dtype=float),
                       np.asarray(getattr(device, "inertia", np.zeros((3, 3))), dtype=float))


def combine_bodies(bodies: Iterable[BodyInertia]) -> BodyInertia | None:
    """Rigid bodies of one frame as one: total mass, common centre, inertia about it
    (parallel-axis theorem); None when there is no mass and no inertia."""
    bodies = [body for body in bodies if body.mass > 0.0 or np.any(body.tensor)]
    if not bodies:
        return None
    mass = sum(body.mass for body in bodies)
    centre = (sum(body.mass * body.centre for body in bodies) / mass if mass > 0.0
              else np.zeros(3))
    tensor = np.zeros((3, 3))
    for body in bodies:
        arm = body.centre - centre
        tensor += body.tensor + body.mass * ((arm @ arm) * np.eye(3) - np.outer(arm, arm))
    return BodyInertia(float(mass), centre, tensor)


def device_payload(devices: Sequence[object]) -> BodyInertia | None:
    """What the devices carry rigidly on the tool, as one body (None: nothing)."""
    return combine_bodies(device_body(device) for device in devices)
