# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
What the grasp looks like: marker geometry of a GraspState, without ROS (no rclpy).

:func:`grasp_markers` turns a solved state and the gripper into a list of :class:`Marker` (the
fields of visualization_msgs/Marker that matter here, in SI units and the ``gripper_base`` frame of
docs/model.md, "Frames and signs"); ``cdr.py`` encodes them as a MarkerArray, which solver_node
publishes and ``softfinger process`` writes, and ``softfinger animate`` draws them back.
Namespaces and ids are fixed, so every message replaces the previous one:

- ``fingers`` 0: LINE_LIST, pivot to fingertip centre, right then left (eqs. 10-11);
- ``fingertips`` 0 (right), 1 (left): TRIANGLE_LIST, the hemisphere of radius a cut by the
  object's face, which stands at a - d from the centre along the face normal, tilted by phi
  (eqs. 6-9, 25-26), so d and the tilt are visible. Pose: the fingertip centre, x along the
  fingertip's axis toward the object, z out of the fingers' plane;
- ``object`` 0: CUBE of object_width x object_height x object_depth, centred at
  O_l + (a - d_l + W_obj/2) n and turned by theta_obj (eqs. 21-22);
- ``normal_forces`` 0 (right), 1 (left): ARROW from each contact point into the object, its
  length proportional to the normal force;
- ``summary`` 0: TEXT_VIEW_FACING with the case, U, d_r and d_l.

Colour by case (:data:`CASE_COLOURS`). Without a minimum (no contact, no minimum) the fingertips
are drawn round and the object, arrows are deleted by id; without any state, a single DELETEALL.
No marker ever carries NaN: only finite numbers of the state are used.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper


# visualization_msgs/Marker constants
ARROW, CUBE, LINE_LIST, TEXT_VIEW_FACING, TRIANGLE_LIST = 0, 1, 5, 9, 11
ADD, DELETE, DELETEALL = 0, 2, 3

FINGERS, FINGERTIPS, OBJECT, NORMAL_FORCES, SUMMARY = (
    'fingers', 'fingertips', 'object', 'normal_forces', 'summary')
RIGHT, LEFT = 0, 1      # ids of the per-finger markers

CASE_COLOURS = {        # RGBA of the fingertips and the object
    GraspStatus.OK: (0.20, 0.70, 0.30, 0.9),
    GraspStatus.OUT_OF_DOMAIN: (1.00, 0.55, 0.00, 0.9),
    GraspStatus.NO_MINIMUM: (0.85, 0.10, 0.10, 0.9),
    GraspStatus.NO_CONTACT: (0.55, 0.55, 0.60, 0.9),
}
CASE_LABELS = {GraspStatus.OK: 'ok', GraspStatus.OUT_OF_DOMAIN: 'out of validity domain',
               GraspStatus.NO_MINIMUM: 'no local minimum', GraspStatus.NO_CONTACT: 'no contact'}
FINGER_COLOUR = (0.25, 0.25, 0.25, 1.0)
OBJECT_ALPHA = 0.6
ARROW_COLOUR = (0.15, 0.35, 0.95, 1.0)
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)


class Marker(NamedTuple):
    """The visualization_msgs/Marker fields this package sets (the others keep their defaults)."""

    ns: str
    id: int  # noqa: A003
    type: int  # noqa: A003
    action: int = ADD
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)   # x, y, z, w
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)        # r, g, b, a
    points: np.ndarray = np.zeros((0, 3))                                   # N x 3 [m]
    text: str = ''


@dataclass(frozen=True)
class MarkerStyle:
    """
    Display-only sizes and mesh resolution of the grasp markers.

    Sizes [m]: the object's extent along its faces (height) and out of the fingers' plane
    (depth); its width is the model's W_obj. ``force_scale`` [m/N] is the arrow length per
    newton; ``rings`` x ``segments`` the fingertip mesh resolution.
    """

    object_height: float = 0.05
    object_depth: float = 0.03
    force_scale: float = 0.0002
    line_width: float = 0.003
    text_height: float = 0.006
    rings: int = 6
    segments: int = 16

    def __post_init__(self) -> None:
        for name in ('object_height', 'object_depth', 'force_scale', 'line_width', 'text_height'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a positive finite number, got {value!r}')


def about_z(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about z."""
    return 0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle)


@lru_cache(maxsize=8)
def _hemisphere(radius: float, rings: int, segments: int) -> np.ndarray:
    """
    Return the triangles (3k x 3 vertices, read-only) of the hemisphere x >= 0 and its base disc.

    The hemisphere has ``radius``; ``rings`` bands of polar angle from the pole (x axis),
    ``segments`` around it.
    """
    beta = np.linspace(0.0, 0.5 * np.pi, rings + 1)             # polar angle from the axis
    gamma = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    b, g = np.meshgrid(beta[1:], gamma, indexing='ij')          # rings x segments
    grid = radius * np.stack([np.cos(b), np.sin(b) * np.cos(g), np.sin(b) * np.sin(g)], axis=-1)
    pole, centre = np.array([radius, 0.0, 0.0]), np.zeros(3)
    nxt = np.roll(np.arange(segments), -1)
    tris = [np.stack([np.broadcast_to(pole, grid[0].shape), grid[0], grid[0][nxt]], axis=1)]
    for k in range(rings - 1):
        lo, hi = grid[k], grid[k + 1]
        tris.append(np.stack([lo, hi, hi[nxt]], axis=1))
        tris.append(np.stack([lo, hi[nxt], lo[nxt]], axis=1))
    rim = grid[-1]
    tris.append(np.stack([np.broadcast_to(centre, rim.shape), rim[nxt], rim], axis=1))  # base
    vertices = np.concatenate(tris).reshape(-1, 3)
    vertices.flags.writeable = False
    return vertices


@lru_cache(maxsize=8)
def _hemisphere_columns(radius: float, rings: int, segments: int) -> tuple[np.ndarray, ...]:
    """Return :func:`_hemisphere`'s vertices and their x and y columns, contiguous (read-only)."""
    vertices = _hemisphere(radius, rings, segments)
    x, y = np.ascontiguousarray(vertices[:, 0]), np.ascontiguousarray(vertices[:, 1])
    x.flags.writeable = y.flags.writeable = False
    return vertices, x, y


def fingertip_mesh(radius: float, depth: float, tilt: float, rings: int = 6,
                   segments: int = 16) -> np.ndarray:
    """
    Return the triangles (3k x 3 vertices) of the fingertip, deformed by the face, in its frame.

    Frame: x the axis toward the object, z out of the fingers' plane. The hemisphere x >= 0 and
    its base disc, with every vertex beyond the face ``x cos(tilt) + y sin(tilt) = a - d`` moved
    radially onto it (eqs. 6-9: the face at its maximum displacement d along its normal).
    ``depth`` 0 is the round fingertip.
    """
    # a face through the centre has no shape
    offset = radius - min(max(depth, 0.0), 0.999 * radius)
    vertices, x, y = _hemisphere_columns(radius, rings, segments)
    reach = x * math.cos(tilt) + y * math.sin(tilt)
    scale = np.ones_like(reach)                     # 1 where the vertex stays (exactly itself)
    np.divide(offset, reach, out=scale, where=reach > offset)
    return vertices * scale[:, None]


def _summary_text(state: GraspState) -> str:
    label = CASE_LABELS[state.status]
    if not state.converged:
        return label
    return (f'{label}: U = {state.energy * 1e3:.3f} mJ, d_r = {state.d_r * 1e3:.3f} mm, '
            f'd_l = {state.d_l * 1e3:.3f} mm')


def grasp_markers(gripper: TwoFingerGripper, state: GraspState | None,
                  style: MarkerStyle = MarkerStyle()) -> list[Marker]:
    """Return the markers of ``state`` (module doc); ``None`` (nothing solved) is one DELETEALL."""
    if state is None:
        return [Marker('', 0, ARROW, DELETEALL)]
    a = gripper.fingertip.radius
    theta_r, theta_l, theta = state.theta_r, state.theta_l, state.theta_obj
    (rx, ry), (lx, ly) = (map(float, o) for o in gripper.fingertip_centres(theta_r, theta_l))
    colour = CASE_COLOURS[state.status]
    lines = np.array([[gripper.finger_spacing, 0.0, 0.0], [rx, ry, 0.0], [0.0, 0.0, 0.0],
                      [lx, ly, 0.0]])
    markers = [Marker(FINGERS, 0, LINE_LIST, scale=(style.line_width, 0.0, 0.0),
                      color=FINGER_COLOUR, points=lines)]
    solved = state.converged
    # fingertip axes toward the object turn with the fingers: pi + theta_r (right), -theta_l (left)
    for tip_id, x, y, axis, depth, tilt in (
            (RIGHT, rx, ry, math.pi + theta_r, state.d_r, theta - theta_r),
            (LEFT, lx, ly, -theta_l, state.d_l, theta + theta_l)):
        if not solved:
            depth, tilt = 0.0, 0.0
        mesh = fingertip_mesh(a, depth, tilt, style.rings, style.segments)
        markers.append(Marker(FINGERTIPS, tip_id, TRIANGLE_LIST, position=(x, y, 0.0),
                              orientation=about_z(axis), color=colour, points=mesh))
    if solved:
        nx, ny = math.cos(theta), math.sin(theta)      # inward normal of the left face
        along = a - state.d_l + 0.5 * gripper.object_width   # O_l to the centre (eqs. 21-22)
        markers.append(Marker(OBJECT, 0, CUBE, position=(lx + along * nx, ly + along * ny, 0.0),
                              orientation=about_z(theta),
                              scale=(gripper.object_width, style.object_height,
                                     style.object_depth),
                              color=(*colour[:3], OBJECT_ALPHA)))
        width = style.line_width
        for arrow_id, cx, cy, sign, force in (
                (RIGHT, rx - (a - state.d_r) * nx, ry - (a - state.d_r) * ny, -1.0, state.force_r),
                (LEFT, lx + (a - state.d_l) * nx, ly + (a - state.d_l) * ny, 1.0, state.force_l)):
            length = sign * style.force_scale * force
            markers.append(Marker(NORMAL_FORCES, arrow_id, ARROW,
                                  scale=(0.4 * width, 0.8 * width, 0.8 * width),
                                  color=ARROW_COLOUR,
                                  points=np.array([[cx, cy, 0.0],
                                                   [cx + length * nx, cy + length * ny, 0.0]])))
    else:
        markers += [Marker(OBJECT, 0, CUBE, DELETE), Marker(NORMAL_FORCES, RIGHT, ARROW, DELETE),
                    Marker(NORMAL_FORCES, LEFT, ARROW, DELETE)]
    top = max(ry, ly) + 0.5 * style.object_height      # just above the object
    markers.append(Marker(SUMMARY, 0, TEXT_VIEW_FACING,
                          position=(0.5 * gripper.finger_spacing, top + style.text_height, 0.0),
                          scale=(0.0, 0.0, style.text_height), color=TEXT_COLOUR,
                          text=_summary_text(state)))
    if not _finite(markers):
        raise ValueError(f'a marker is not finite for {state!r}')
    return markers


def _finite(markers: list[Marker]) -> bool:
    """Return whether every number of ``markers`` is finite."""
    # A NaN or infinite term makes a sum non-finite, so a finite sum settles it in one call per
    # array; only a non-finite one (or an overflow of finite terms) is checked term by term.
    scalars = [v for m in markers for v in (*m.position, *m.orientation, *m.scale)]
    if math.isfinite(sum(scalars)) and math.isfinite(
            float(np.concatenate([m.points.ravel() for m in markers]).sum())):
        return True
    return (all(map(math.isfinite, scalars))
            and all(np.isfinite(m.points).all() for m in markers))
