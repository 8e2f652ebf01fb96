# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger animate``: recorded grasp_markers drawn top-down as ``swing.gif`` and ``grasp.png``.

Every frame is drawn from the MarkerArray messages alone (as RViz or Foxglove would show them,
looking down the z axis of the frame), never from the model: :class:`MarkerScene` applies each
message's ADD / DELETE / DELETEALL actions by (ns, id), and :func:`draw_scene` draws what is
left -- LINE_LIST segments, TRIANGLE_LIST meshes (projected onto xy), CUBE footprints, ARROWs and
texts, each marker's points moved by its pose. Artists carry ``gid = "ns/id"``, plus
``"ns/id/centre"`` for a mesh's pose position, so a test can read the drawn geometry back.

The marker topic is found by type (visualization_msgs/msg/MarkerArray) and name (ending in
``grasp_markers``), so ``/gripper/grasp_markers`` of a namespaced recording works; the messages
are decoded with mcap-ros2-support's public ``DecoderFactory`` from the definition the bag
embeds. The messages are drawn in log-time order: a bag whose messages go back in time (e.g. a
chunk written twice) is sorted, each repeated message drawn once, with a warning; a marker with a
non-finite number is an error naming the file, the message and the marker. No rclpy.
"""
from __future__ import annotations

import math
from pathlib import Path
import sys

import matplotlib


matplotlib.use('Agg')
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.patches import FancyArrowPatch, Polygon  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402
from softfinger_ros.core.frames import yaw_from_quaternion  # noqa: E402
from softfinger_ros.core.grasp_markers import (ADD, ARROW, CUBE, DELETE, DELETEALL,  # noqa: E402
                                               LINE_LIST, TEXT_VIEW_FACING, TRIANGLE_LIST)
from softfinger_ros.io import msg_schemas  # noqa: E402
from softfinger_ros.io.bag_reader import (BagError, BagReader, MAX_CHUNK_BYTES,  # noqa: E402
                                          Schema)


MARKER_SUFFIX = 'grasp_markers'


def rotate(points: np.ndarray, orientation) -> np.ndarray:
    """Return ``points`` (rows) rotated by the quaternion ``orientation`` (with x, y, z, w)."""
    q = np.array([orientation.x, orientation.y, orientation.z, orientation.w], dtype=float)
    norm = np.linalg.norm(q)
    x, y, z, w = q / norm if norm > 0 else (0.0, 0.0, 0.0, 1.0)
    matrix = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                       [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                       [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return points @ matrix.T


def _in_frame(marker, points: np.ndarray) -> np.ndarray:
    """Return marker-local points in the header's frame (pose applied)."""
    p = marker.pose.position
    return rotate(points, marker.pose.orientation) + np.array([p.x, p.y, p.z])


def _points(marker) -> np.ndarray:
    return np.array([(p.x, p.y, p.z) for p in marker.points], dtype=float).reshape(-1, 3)


def cube_footprint(marker) -> np.ndarray:
    """
    Return the 4 xy corners of a CUBE's top face in the frame.

    They are its outline seen from above when it turns about z only, as the grasped block does.
    """
    s = marker.scale
    half = 0.5 * np.array([[1, 1, 1], [-1, 1, 1], [-1, -1, 1], [1, -1, 1]]) * [s.x, s.y, s.z]
    return _in_frame(marker, half)[:, :2]


class MarkerScene:
    """The markers a viewer shows after each MarkerArray: (ns, id) -> the latest ADDed marker."""

    def __init__(self) -> None:
        self.markers: dict[tuple[str, int], object] = {}

    def apply(self, array) -> None:
        for marker in array.markers:
            if marker.action == DELETEALL:
                self.markers.clear()
            elif marker.action == DELETE:
                self.markers.pop((marker.ns, marker.id), None)
            elif marker.action == ADD:
                self.markers[(marker.ns, marker.id)] = marker


def _rgba(marker, alpha: float | None = None):
    c = marker.color
    return (c.r, c.g, c.b, c.a if alpha is None else alpha)


def draw_scene(ax, markers) -> list:
    """
    Draw ``markers`` (a :attr:`MarkerScene.markers` dict's values) top-down onto ``ax``.

    Return the artists (each with ``gid`` ``ns/id``).
    """
    artists = []
    for marker in sorted(markers, key=lambda m: (m.type == TEXT_VIEW_FACING, m.type, m.ns, m.id)):
        gid = f'{marker.ns}/{marker.id}'
        if marker.type == LINE_LIST:
            xy = _in_frame(marker, _points(marker))[:, :2]
            artist = LineCollection(xy[: len(xy) // 2 * 2].reshape(-1, 2, 2),
                                    colors=[_rgba(marker)], linewidths=3.0, zorder=3)
            ax.add_collection(artist)
        elif marker.type == TRIANGLE_LIST:
            xy = _in_frame(marker, _points(marker))[:, :2]
            colour = _rgba(marker, 1.0)
            artist = PolyCollection(xy[: len(xy) // 3 * 3].reshape(-1, 3, 2), facecolors=[colour],
                                    edgecolors=[colour], linewidths=0.3, zorder=2)
            ax.add_collection(artist)
            p = marker.pose.position
            (centre,) = ax.plot([p.x], [p.y], 'k+', ms=6, zorder=4)
            centre.set_gid(gid + '/centre')
            artists.append(centre)
        elif marker.type == CUBE:
            artist = Polygon(cube_footprint(marker), closed=True, facecolor=_rgba(marker),
                             edgecolor='black', linewidth=1.0, zorder=1)
            ax.add_patch(artist)
        elif marker.type == ARROW and len(marker.points) >= 2:
            start, end = _in_frame(marker, _points(marker)[:2])[:, :2]
            artist = FancyArrowPatch(tuple(start), tuple(end), arrowstyle='-|>', mutation_scale=10,
                                     color=_rgba(marker), linewidth=1.5, zorder=5)
            ax.add_patch(artist)
        elif marker.type == TEXT_VIEW_FACING:
            p = marker.pose.position
            artist = ax.text(p.x, p.y, marker.text, ha='center', va='bottom', fontsize=8,
                             color='black', zorder=6)
        else:
            continue
        artist.set_gid(gid)
        artists.append(artist)
    return artists


def marker_topic(path, channels) -> str:
    """
    Return the one MarkerArray topic whose name ends in ``grasp_markers``.

    BagError if there is none, or more than one.
    """
    found = sorted({c.topic for c in channels if c.type_name == msg_schemas.MARKER_ARRAY
                    and c.topic.rsplit('/', 1)[-1] == MARKER_SUFFIX})
    if len(found) != 1:
        what = f"several ({', '.join(found)}): pass --topic" if found else 'none'
        raise BagError(f'{path}: grasp markers: {what} -- a {msg_schemas.MARKER_ARRAY} topic '
                       f"named '.../{MARKER_SUFFIX}' is needed (record it, or run softfinger "
                       'process)')
    return found[0]


def _finite_marker(marker) -> bool:
    """Return whether every number a drawing uses of ``marker`` is finite."""
    p, q, s = marker.pose.position, marker.pose.orientation, marker.scale
    numbers = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, s.x, s.y, s.z]
    numbers += [c for point in marker.points for c in (point.x, point.y, point.z)]
    return all(map(math.isfinite, numbers))


def read_marker_arrays(path: str | Path, topic: str | None = None,
                       max_chunk_bytes: int = MAX_CHUNK_BYTES) -> tuple[str, list]:
    """
    Return (topic, decoded MarkerArray messages in log-time order) of the bag's grasp markers.

    A bag out of log-time order is sorted, each repeated message (same log time, same bytes)
    kept once, with a warning on stderr. BagError naming the file for a message that does not
    decode or a marker with a non-finite number.
    """
    raw: dict[str, list] = {}
    decoders: dict[int, object] = {}
    channels = {}
    with BagReader(path, max_chunk_bytes) as reader:
        for msg in reader.messages(None, check_order=False):
            channel = msg.channel
            channels[channel.id] = channel
            if channel.type_name != msg_schemas.MARKER_ARRAY or (
                    topic is not None and channel.topic != topic):
                continue
            if channel.id not in decoders:
                schema = channel.schema
                if not schema.data:
                    schema = Schema(schema.id, schema.name, 'ros2msg', msg_schemas.definition(
                        msg_schemas.MARKER_ARRAY).encode())
                try:
                    decoders[channel.id] = DecoderFactory().decoder_for('cdr', schema)
                except Exception as exc:   # the definition's parser raises what it hits
                    raise BagError(f'{path}: {channel.topic}: its {schema.name} definition does '
                                   f'not parse: {exc}') from None
            raw.setdefault(channel.topic, []).append((msg.log_time, bytes(msg.data),
                                                      channel.id))
    if topic is None:
        topic = marker_topic(path, channels.values())
    elif topic not in raw:
        raise BagError(f'{path}: no {msg_schemas.MARKER_ARRAY} messages on {topic}')
    messages = raw.get(topic, [])
    ordered = sorted(dict.fromkeys(messages), key=lambda m: m[0])   # stable, repeats once
    if ordered != messages:
        print(f'softfinger animate: warning: {path}: {topic} goes back in time (e.g. a chunk '
              f'written twice): drawn in log-time order, {len(messages) - len(ordered)} '
              'repeated messages dropped', file=sys.stderr, flush=True)
    arrays = []
    for log_time, data, channel_id in ordered:
        try:
            array = decoders[channel_id](data)
        except Exception as exc:   # the generic decoder raises what its parser hits
            raise BagError(f'{path}: {topic} at log time {log_time} ns: '
                           f'not a {msg_schemas.MARKER_ARRAY}: {exc}') from None
        for marker in array.markers:
            if not _finite_marker(marker):
                raise BagError(f'{path}: {topic} at log time {log_time} ns: marker '
                               f'{marker.ns}/{marker.id} has a non-finite pose, scale or point')
        arrays.append(array)
    return topic, arrays


def _scenes(arrays) -> list[list]:
    scene, frames = MarkerScene(), []
    for array in arrays:
        scene.apply(array)
        frames.append(list(scene.markers.values()))
    return frames


def _limits(frames) -> tuple[tuple[float, float], tuple[float, float]]:
    xy = [np.zeros((1, 2))]
    for markers in frames:
        for m in markers:
            if m.type == CUBE:
                xy.append(cube_footprint(m))
            elif m.type in (LINE_LIST, TRIANGLE_LIST, ARROW) and len(m.points):
                xy.append(_in_frame(m, _points(m))[:, :2])
            elif m.type == TEXT_VIEW_FACING:
                xy.append(np.array([[m.pose.position.x, m.pose.position.y]]))
    xy = np.concatenate(xy)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 1e-3
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + 2 * pad)


def _figure(limits, frame_id: str):
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_aspect('equal')
    ax.set_xlabel(f'x [m] ({frame_id})')
    ax.set_ylabel('y [m]')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, ax


def _tilt(markers) -> float:
    """
    Return |rotation about z| of the frame's CUBE (-1 without one).

    The still shows the most tilted.
    """
    for m in markers:
        if m.type == CUBE:
            q = m.pose.orientation
            return abs(yaw_from_quaternion(q.x, q.y, q.z, q.w))
    return -1.0


def _write_gif(path: Path, frames, limits, frame_id: str, title: str, fps: float) -> None:
    """
    Write the GIF at ``path``, one frame per scene.

    The axes are drawn once, each scene's artists over a copy of them (blitting); each frame has
    its own palette (the case colours change).
    """
    fig, ax = _figure(limits, frame_id)
    ax.set_title(title, fontsize=9)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for markers in frames:
        canvas.restore_region(background)
        artists = draw_scene(ax, markers)
        for artist in artists:
            ax.draw_artist(artist)
        rgb = Image.frombuffer('RGBA', canvas.get_width_height(),
                               canvas.buffer_rgba()).convert('RGB')
        images.append(rgb.quantize(colors=64, method=Image.Quantize.FASTOCTREE,
                                   dither=Image.Dither.NONE))
        for artist in artists:
            artist.remove()
    plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=False)


def animate_bag(path: str | Path, out_dir: str | Path = '.', *, topic: str | None = None,
                fps: float = 30.0, every: int = 1,
                max_chunk_bytes: int = MAX_CHUNK_BYTES) -> list[Path]:
    """
    Write ``swing.gif`` and ``grasp.png`` into ``out_dir``; return their paths.

    ``swing.gif`` shows every ``every``-th marker message, at ``fps``; ``grasp.png`` the frame
    whose object is turned most.
    """
    if every < 1 or not (math.isfinite(fps) and fps > 0):
        raise ValueError(f'--every must be >= 1 and --fps > 0, got {every!r}, {fps!r}')
    topic, arrays = read_marker_arrays(path, topic, max_chunk_bytes)
    frames = [f for f in _scenes(arrays) if f]
    if not frames:
        raise BagError(f'{path}: {topic} has no markers to draw (only deletions)')
    frame_id = arrays[0].markers[0].header.frame_id or 'frame'
    limits = _limits(frames)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    gif = out_dir / 'swing.gif'
    _write_gif(gif, frames[::every], limits, frame_id, topic, fps)

    fig, ax = _figure(limits, frame_id)
    draw_scene(ax, max(frames, key=_tilt))
    ax.set_title(f'{Path(path).name}: {topic}', fontsize=9)
    still = out_dir / 'grasp.png'
    fig.savefig(still, dpi=120)
    plt.close(fig)
    return [gif, still]
