"""Analytic rigid-body quantities of the rig in servo coordinates (numpy; the servo-space
inertia, which the servo loop asks for every few tens of milliseconds, compiled with numba).

Used to check the simulation (static holding torques under gravity) and by the servo
drives (the servo-space inertia that makes the stiff motor loop implicit). Each rod is a
uniform slender rod between its two ball joints: its centre of mass moves with the mean
of its end velocities, and its kinetic energy is m/6 (|v_a|^2 + v_a . v_b + |v_b|^2).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from rig import kinematics
from rig.geometry import PlatformGeometry
from rig.inertia import BodyInertia, horn_inertia, platform_inertia, tool_inertia

__all__ = ["platform_spatial_inertia", "servo_mass_matrix", "static_servo_torques"]


def _skew(vector: np.ndarray) -> np.ndarray:
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _platform_bodies(geometry: PlatformGeometry, rotation: np.ndarray,
                     payload: BodyInertia | None = None):
    """(mass, centre from the platform origin, inertia about the centre), base frame:
    plate, tool and the devices' payload (rig.payload) when there is one."""
    bodies = (platform_inertia(geometry), tool_inertia(geometry))
    if payload is not None:
        bodies += (payload,)
    for body in bodies:
        yield body.mass, rotation @ body.centre, rotation @ body.tensor @ rotation.T


def platform_spatial_inertia(geometry: PlatformGeometry, pose: np.ndarray,
                             payload: BodyInertia | None = None) -> np.ndarray:
    """6x6 inertia of platform + tool (+ payload) for the twist [v; omega] of the
    platform origin."""
    pose = np.asarray(pose, dtype=float)
    rotation = kinematics.rotation_matrices(pose[3], pose[4], pose[5])
    inertia = np.zeros((6, 6))
    for mass, centre, tensor in _platform_bodies(geometry, rotation, payload):
        c = _skew(centre)
        inertia[:3, :3] += mass * np.eye(3)
        inertia[:3, 3:] += -mass * c
        inertia[3:, :3] += mass * c
        inertia[3:, 3:] += tensor - mass * c @ c
    return inertia


def _leg_velocity_maps(
    geometry: PlatformGeometry, pose: np.ndarray, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horn-tip and platform-anchor velocities per unit servo rates, and J^-1."""
    poses, servo = pose[None, :], angles[None, :]
    j_inverse = kinematics.jacobian_inverse(geometry, poses, servo)[0]
    tangents = geometry.horn_length * (
        -np.sin(angles)[:, None] * geometry.horn_directions
        + np.cos(angles)[:, None] * np.array([0.0, 0.0, 1.0])
    )
    tip_maps = np.zeros((6, 3, 6))
    tip_maps[np.arange(6), :, np.arange(6)] = tangents
    origin = pose[:3] + np.array([0.0, 0.0, geometry.home_height])
    arms = kinematics.platform_points(geometry, poses)[0] - origin
    point_maps = np.empty((6, 3, 6))
    for i in range(6):
        # v_P = v + omega x r = [I, -[r]x] twist
        point_maps[i] = np.hstack([np.eye(3), -_skew(arms[i])]) @ j_inverse
    return tip_maps, point_maps, j_inverse


@functools.lru_cache(maxsize=16)
def _mass_constants(geometry: PlatformGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Per geometry: platform + tool spatial inertia in the platform frame (6, 6), and
    each horn's inertia about its shaft (6,)."""
    body_inertia = platform_spatial_inertia(geometry, np.zeros(6))
    horns = np.empty(6)
    for i in range(6):
        horn = horn_inertia(geometry, i)
        axis = geometry.servo_axes[i]
        lever = horn.centre - axis * (axis @ horn.centre)
        horns[i] = axis @ horn.tensor @ axis + horn.mass * lever @ lever
    body_inertia.setflags(write=False)
    horns.setflags(write=False)
    return body_inertia, horns


def _payload_spatial_inertia(payload: BodyInertia) -> np.ndarray:
    """The payload's spatial inertia (6, 6) in the platform frame, about its origin."""
    c = _skew(payload.centre)
    inertia = np.zeros((6, 6))
    inertia[:3, :3] = payload.mass * np.eye(3)
    inertia[:3, 3:] = -payload.mass * c
    inertia[3:, :3] = payload.mass * c
    inertia[3:, 3:] = payload.tensor - payload.mass * c @ c
    return inertia


@numba.njit(cache=True, error_model="numpy")
def _rotation_kernel(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) of one pose, as rig.kinematics.rotation_matrices."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def servo_mass_matrix(
    geometry: PlatformGeometry,
    pose: np.ndarray,
    angles: np.ndarray,
    reflected_rotor_inertia: float = 0.0,
    payload: BodyInertia | None = None,
) -> np.ndarray:
    """Servo-space inertia M with kinetic energy 1/2 Delta'^T M Delta', (6, 6) kg m^2.

    Platform + tool (+ the devices' payload, optional) through J^-1 (their spatial
    inertia rotated from the platform frame), each horn about its shaft, each rod from its
    end velocities (module docstring); all six legs at once, for one configuration.
    """
    body_inertia, horns = _mass_constants(geometry)
    if payload is not None:
        body_inertia = body_inertia + _payload_spatial_inertia(payload)
    return _servo_mass_matrix(
        np.asarray(pose, dtype=float), np.asarray(angles, dtype=float),
        geometry.platform_anchors, geometry.base_anchors, geometry.horn_directions,
        geometry.horn_length, geometry.home_height, geometry.rod_mass, body_inertia,
        horns + reflected_rotor_inertia,
    )


@numba.njit(cache=True, error_model="numpy")
def _servo_mass_matrix(pose, angles, platform_anchors, base_anchors, horn_directions,
                       horn_length, home_height, rod_mass, body_inertia, shaft_inertias):
    # Compiled, with the 6x6 products written out: the servo loop asks for M every few
    # tens of milliseconds, and as numpy calls on 6x6 arrays it cost several times more in
    # call overhead than in arithmetic.
    rotation = _rotation_kernel(pose[3], pose[4], pose[5])
    origin = np.array([pose[0], pose[1], pose[2] + home_height])
    arms = platform_anchors @ rotation.T  # r_i = R p_i
    jacobian = np.empty((6, 6))  # paper eq. 3, as rig.kinematics.jacobian
    tangents = np.empty((6, 3))  # horn-tip velocity per servo rate, t_i
    for i in range(6):
        cos, sin = math.cos(angles[i]), math.sin(angles[i])
        tip = base_anchors[i] + horn_length * cos * horn_directions[i]
        tip[2] += horn_length * sin
        rod = arms[i] + origin - tip  # u_i
        tangents[i] = -horn_length * sin * horn_directions[i]
        tangents[i, 2] += horn_length * cos
        denominator = rod @ tangents[i]
        r = arms[i]
        jacobian[i, :3] = rod / denominator
        jacobian[i, 3] = (r[1] * rod[2] - r[2] * rod[1]) / denominator  # r_i x u_i
        jacobian[i, 4] = (r[2] * rod[0] - r[0] * rod[2]) / denominator
        jacobian[i, 5] = (r[0] * rod[1] - r[1] * rod[0]) / denominator
    j_inverse = np.linalg.inv(jacobian)
    # platform + tool: (R^T J^-1)^T I_body (R^T J^-1), J^-1 rotated into the platform frame
    local = np.zeros((6, 6))
    for a in range(3):
        for b in range(3):
            for j in range(6):
                local[a, j] += rotation[b, a] * j_inverse[b, j]
                local[3 + a, j] += rotation[b, a] * j_inverse[3 + b, j]
    weighted = np.zeros((6, 6))  # I_body (R^T J^-1)
    for a in range(6):
        for b in range(6):
            for j in range(6):
                weighted[a, j] += body_inertia[a, b] * local[b, j]
    mass = np.zeros((6, 6))
    for j in range(6):
        for k in range(6):
            for a in range(6):
                mass[j, k] += local[a, j] * weighted[a, k]
    # rod i: m/6 (|v_a|^2 + v_a . v_b + |v_b|^2) with v_a = t_i (servo i only) and v_b the
    # anchor's velocity v + omega x r_i = J^-1[:3] - [r_i]x J^-1[3:], per servo rate
    anchor = np.empty((3, 6))
    for i in range(6):
        x, y, z = arms[i, 0], arms[i, 1], arms[i, 2]
        for j in range(6):
            wx, wy, wz = j_inverse[3, j], j_inverse[4, j], j_inverse[5, j]
            anchor[0, j] = j_inverse[0, j] - (y * wz - z * wy)
            anchor[1, j] = j_inverse[1, j] - (z * wx - x * wz)
            anchor[2, j] = j_inverse[2, j] - (x * wy - y * wx)
        for j in range(6):
            cross = (tangents[i, 0] * anchor[0, j] + tangents[i, 1] * anchor[1, j]
                     + tangents[i, 2] * anchor[2, j])  # t_i . v_b
            mass[i, j] += rod_mass / 6.0 * cross
            mass[j, i] += rod_mass / 6.0 * cross
            for k in range(6):
                mass[j, k] += rod_mass / 3.0 * (anchor[0, j] * anchor[0, k]
                                                + anchor[1, j] * anchor[1, k]
                                                + anchor[2, j] * anchor[2, k])
        mass[i, i] += shaft_inertias[i] + rod_mass / 3.0 * (tangents[i] @ tangents[i])
    return mass


def static_servo_torques(
    geometry: PlatformGeometry,
    pose: np.ndarray,
    gravity: np.ndarray,
    angles: np.ndarray | None = None,
    payload: BodyInertia | None = None,
) -> np.ndarray:
    """Servo torques that hold the rig still at ``pose`` under ``gravity`` (m/s^2), N m (6,).

    Virtual work: tau = -sum_b (m_b g) . d x_b / d Delta for the horns, rods (centre of
    mass at the rod's midpoint) and platform + tool (+ payload, optional; through J^-T,
    paper eq. 3).
    """
    pose = np.asarray(pose, dtype=float)
    gravity = np.asarray(gravity, dtype=float)
    if angles is None:
        solution = kinematics.inverse(geometry, pose)
        solution.require_feasible()
        angles = solution.angles[0]
    tip_maps, point_maps, j_inverse = _leg_velocity_maps(geometry, pose, angles)
    rotation = kinematics.rotation_matrices(pose[3], pose[4], pose[5])
    wrench = np.zeros(6)
    for mass, centre, _ in _platform_bodies(geometry, rotation, payload):
        wrench[:3] += mass * gravity
        wrench[3:] += np.cross(centre, mass * gravity)
    generalized = j_inverse.T @ wrench
    for i in range(6):
        generalized[i] += horn_inertia(geometry, i).mass * gravity @ tip_maps[i][:, i] / 2.0
        generalized += geometry.rod_mass * gravity @ (tip_maps[i] + point_maps[i]) / 2.0
    return -generalized
