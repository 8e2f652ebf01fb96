# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
grasp_markers: the geometry, the CDR, and process's markers in bag time.

The geometry against the gripper written out by hand (docs/model.md, "Frames and signs"), the
CDR against mcap-ros2-support's generic encoder and rclpy, and process's markers in bag time,
read back by rosbags.
"""
import math
from pathlib import Path

from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from softfinger_ros.core.grasp_markers import (ADD, ARROW, CUBE, DELETE, DELETEALL, fingertip_mesh,
                                               grasp_markers, LINE_LIST, MarkerStyle,
                                               TEXT_VIEW_FACING, TRIANGLE_LIST)
from softfinger_ros.core.gripper import GraspState, GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.logic.message_conversion import grasp_marker_bytes
from softfinger_ros.tools.make_bag import make_swing_bag
from softfinger_ros.tools.process import MARKER_TOPIC, process_bag


GRIPPER = paper_gripper()
A = GRIPPER.fingertip.radius
L, W_FI, W_OBJ = GRIPPER.finger_length, GRIPPER.finger_spacing, GRIPPER.object_width
ROOT = Path(__file__).resolve().parents[1]


def tracked_state(theta_r, theta_l, steps=40):
    """
    Return the tracked minimum at the end of a straight path from the phase-1 grasp.

    The phase-1 grasp is (8 deg, 8 deg).
    """
    solver = QuasiStaticSolver(GRIPPER)
    start = math.radians(8.0)
    for k in range(steps + 1):
        state = solver.solve(start + (theta_r - start) * k / steps,
                             start + (theta_l - start) * k / steps)
    return state


def by_key(markers):
    return {(m.ns, m.id): m for m in markers}


def rotate_z(points, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def yaw(q):
    x, y, z, w = q
    return 2.0 * math.atan2(z, w)


# ---- the fingertip mesh (eqs. 6-9) --------------------------------------------------------------
@pytest.mark.parametrize('depth, tilt', [(0.005, 0.0), (0.007, 0.3), (0.002, -0.5)])
def test_mesh_is_the_hemisphere_cut_by_the_face(depth, tilt):
    v = fingertip_mesh(A, depth, tilt)
    normal = np.array([math.cos(tilt), math.sin(tilt), 0.0])
    reach = v @ normal
    radius = np.linalg.norm(v, axis=1)
    assert v[:, 0].min() >= -1e-15 and radius.max() <= A * (1 + 1e-12)     # inside the hemisphere
    assert reach.max() == pytest.approx(A - depth, abs=1e-12)              # the face at a - d
    on_face = np.isclose(reach, A - depth, atol=1e-12)
    elsewhere = ~on_face
    # every other vertex is on the sphere or on the base disc x = 0
    assert np.all(np.isclose(radius[elsewhere], A) | np.isclose(v[elsewhere, 0], 0.0, atol=1e-15))
    # the flat patch lies inside the contact circle of radius sqrt(a^2 - (a - d)^2) about its foot
    patch = np.linalg.norm(v[on_face] - (A - depth) * normal, axis=1)
    contact_radius = math.sqrt(A * A - (A - depth) ** 2)
    assert patch.max() <= contact_radius * (1 + 1e-12)
    assert patch.max() >= 0.6 * contact_radius and on_face.sum() >= 20     # and it is visible


def test_round_fingertip_without_displacement():
    v = fingertip_mesh(A, 0.0, 0.4)
    radius = np.linalg.norm(v, axis=1)
    assert np.all(np.isclose(radius, A) | np.isclose(v[:, 0], 0.0))
    assert v[:, 0].max() == pytest.approx(A)


# ---- the markers of a solved grasp --------------------------------------------------------------
def test_markers_of_a_tilted_grasp_are_the_gripper_geometry():
    """
    Phase 2 of the swing (theta_r = 28 deg, theta_l = -12 deg).

    Fingers, faces, object, arrows.
    """
    tr, tl = math.radians(28.0), math.radians(-12.0)
    state = tracked_state(tr, tl)
    assert state.status is GraspStatus.OK and state.theta_obj < -0.01 and state.d_l > state.d_r
    style = MarkerStyle(object_height=0.05, object_depth=0.03)
    markers = grasp_markers(GRIPPER, state, style)
    m = by_key(markers)
    assert [(k, marker.type) for k, marker in m.items()] == [
        (('fingers', 0), LINE_LIST), (('fingertips', 0), TRIANGLE_LIST),
        (('fingertips', 1), TRIANGLE_LIST), (('object', 0), CUBE),
        (('normal_forces', 0), ARROW), (('normal_forces', 1), ARROW),
        (('summary', 0), TEXT_VIEW_FACING)]
    assert all(marker.action == ADD for marker in markers)

    o_r = np.array([W_FI - L * math.sin(tr), L * math.cos(tr), 0.0])       # eqs. 10-11 by hand
    o_l = np.array([L * math.sin(tl), L * math.cos(tl), 0.0])
    np.testing.assert_allclose(m['fingers', 0].points,
                               [[W_FI, 0, 0], o_r, [0, 0, 0], o_l], atol=1e-15)

    cube = m['object', 0]
    th = state.theta_obj
    n = np.array([math.cos(th), math.sin(th), 0.0])
    # the default object point (state.x, state.y) is the block's centre
    np.testing.assert_allclose(cube.position, [state.x, state.y, 0.0], atol=1e-15)
    assert yaw(cube.orientation) == pytest.approx(th, abs=1e-15)
    assert cube.scale == (W_OBJ, 0.05, 0.03)
    centre = np.array(cube.position)

    for tip_id, o, face_side in ((0, o_r, +1.0), (1, o_l, -1.0)):
        tip = m['fingertips', tip_id]
        np.testing.assert_allclose(tip.position, o, atol=1e-15)
        world = rotate_z(tip.points, yaw(tip.orientation)) + o
        # along n, every vertex is outside the block and the flattened ones lie on its face
        along = (world - centre) @ n * face_side
        assert along.min() == pytest.approx(0.5 * W_OBJ, abs=1e-12)
        assert np.isclose(along, 0.5 * W_OBJ, atol=1e-12).sum() >= 20

    for arrow_id, face_side, force in ((0, +1.0, state.force_r), (1, -1.0, state.force_l)):
        start, end = m['normal_forces', arrow_id].points
        assert (start - centre) @ n == pytest.approx(face_side * 0.5 * W_OBJ, abs=1e-12)
        np.testing.assert_allclose(end - start, -face_side * style.force_scale * force * n,
                                   atol=1e-15)
    text = m['summary', 0].text
    assert f'U = {state.energy * 1e3:.3f} mJ' in text and f'd_l = {state.d_l * 1e3:.3f} mm' in text


def colour_name(rgba):
    """Name an RGBA colour with the words of docs/nodes.md ("Colour by case")."""
    r, g, b, _ = rgba
    if max(r, g, b) - min(r, g, b) < 0.15:
        return 'grey'
    if g > 1.5 * max(r, b):
        return 'green'
    if r > 0.8 and 0.3 < g < 0.75 and b < 0.3:
        return 'orange'
    if r > 0.6 and max(g, b) < 0.3:
        return 'red'
    return f'unnamed {rgba}'


def test_cases_colours_deletions_and_never_nan():
    """
    Colour and deletions by case, as docs/nodes.md says (not as the code's own state says).

    Green = valid grasp, orange = outside the validity domain, red = no local minimum, grey = no
    contact; without a minimum (no contact, no minimum) the fingertips are round and the object
    and the arrows are deleted.
    """
    ok = tracked_state(math.radians(10.0), math.radians(10.0))
    open_fingers = QuasiStaticSolver(GRIPPER).solve(-0.1, -0.1)
    nan = float('nan')
    squeezed = GraspState(0.9, 0.9, GraspStatus.NO_MINIMUM, d_r=nan, d_l=nan, energy=nan,
                          force_r=nan, force_l=nan)
    beyond = ok._replace(status=GraspStatus.OUT_OF_DOMAIN, d_r=1.2 * A, d_l=1.2 * A)
    assert open_fingers.status is GraspStatus.NO_CONTACT
    decode = generate_dynamic(
        msg_schemas.MARKER_ARRAY,
        msg_schemas.definition(msg_schemas.MARKER_ARRAY))[msg_schemas.MARKER_ARRAY]
    keys = set()
    for state, colour, object_shown in ((ok, 'green', True), (beyond, 'orange', True),
                                        (squeezed, 'red', False), (open_fingers, 'grey', False)):
        markers = grasp_markers(GRIPPER, state)
        m = by_key(markers)
        keys.add(frozenset(m))
        assert colour_name(m['fingertips', 0].color) == colour, state.status
        assert colour_name(m['fingertips', 1].color) == colour, state.status
        assert (m['object', 0].action == ADD) is object_shown
        assert all((m['normal_forces', i].action == ADD) is object_shown for i in (0, 1))
        if object_shown:
            assert colour_name(m['object', 0].color) == colour
        else:               # round fingertips
            assert np.linalg.norm(m['fingertips', 0].points, axis=1).max() == pytest.approx(A)
        decoded = decode(grasp_marker_bytes(GRIPPER, state, 5, 'gripper_base', MarkerStyle()))
        values = [v for mk in decoded.markers
                  for v in (mk.pose.position.x, mk.pose.position.y, mk.pose.orientation.z,
                            mk.pose.orientation.w, mk.scale.x, mk.scale.y, mk.scale.z)]
        values += [c for mk in decoded.markers for p in mk.points for c in (p.x, p.y, p.z)]
        assert all(math.isfinite(v) for v in values)
    assert len(keys) == 1     # the same ns/ids always
    (only,) = grasp_markers(GRIPPER, None)
    assert only.action == DELETEALL
    assert by_key(grasp_markers(GRIPPER, open_fingers))['object', 0].action == DELETE


# ---- the CDR ------------------------------------------------------------------------------------
def _as_dict(marker, sec, nanosec, frame_id):
    zero = {'sec': 0, 'nanosec': 0}
    return {'header': {'stamp': {'sec': sec, 'nanosec': nanosec}, 'frame_id': frame_id},
            'ns': marker.ns, 'id': marker.id, 'type': marker.type, 'action': marker.action,
            'pose': {'position': dict(zip('xyz', marker.position)),
                     'orientation': dict(zip('xyzw', marker.orientation))},
            'scale': dict(zip('xyz', marker.scale)), 'color': dict(zip('rgba', marker.color)),
            'lifetime': zero, 'frame_locked': False,
            'points': [dict(zip('xyz', p)) for p in np.asarray(marker.points).tolist()],
            'colors': [], 'texture_resource': '',
            'texture': {'header': {'stamp': zero, 'frame_id': ''}, 'format': '', 'data': b''},
            'uv_coordinates': [], 'text': marker.text, 'mesh_resource': '',
            'mesh_file': {'filename': '', 'data': b''}, 'mesh_use_embedded_materials': False}


@pytest.mark.parametrize('which', ['ok', 'none', 'no_contact'])
def test_marker_array_cdr_matches_the_generic_encoder_and_rclpy(which):
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    state = {'ok': tracked_state(0.3, 0.0), 'none': None,
             'no_contact': QuasiStaticSolver(GRIPPER).solve(-0.2, 0.0)}[which]
    markers = grasp_markers(GRIPPER, state)
    ours = cdr.encode_marker_array(1765000003, 999_999_999, 'gripper_base', markers)
    encode = serialize_dynamic(
        msg_schemas.MARKER_ARRAY,
        msg_schemas.definition(msg_schemas.MARKER_ARRAY))[msg_schemas.MARKER_ARRAY]
    assert ours == encode({'markers': [_as_dict(m, 1765000003, 999_999_999, 'gripper_base')
                                       for m in markers]})
    msg = deserialize_message(ours, MarkerArray)
    assert [(mk.ns, mk.id, mk.type, mk.action) for mk in msg.markers] == \
        [(m.ns, m.id, m.type, m.action) for m in markers]
    for mk, m in zip(msg.markers, markers):
        assert (mk.header.stamp.sec, mk.header.stamp.nanosec) == (1765000003, 999_999_999)
        assert mk.header.frame_id == 'gripper_base' and mk.text == m.text
        np.testing.assert_array_equal(np.reshape([(p.x, p.y, p.z) for p in mk.points], (-1, 3)),
                                      np.asarray(m.points).reshape(-1, 3))


# ---- process: the markers in bag time -----------------------------------------------------------
def test_process_writes_the_markers_at_marker_rate_in_bag_time(tmp_path):
    inp, out = tmp_path / 'in.mcap', tmp_path / 'out.mcap'
    make_swing_bag(inp, rate_hz=100.0, swings=1)
    summary = process_bag(inp, out)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([out], default_typestore=typestore) as reader:     # rosbags reads them back
        rows = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()
                if c.topic in (MARKER_TOPIC, '/object_pose')]
        (marker_conn,) = [c for c in reader.connections if c.topic == MARKER_TOPIC]
        assert marker_conn.msgtype == msg_schemas.MARKER_ARRAY
    markers = [(t, m) for topic, t, m in rows if topic == MARKER_TOPIC]
    poses = {(m.header.stamp.sec, m.header.stamp.nanosec): m for topic, _, m in rows
             if topic == '/object_pose'}
    assert summary.written[MARKER_TOPIC] == len(markers)
    times = [t for t, _ in markers]
    with AnyReader([inp], default_typestore=typestore) as reader:
        inputs = [(t, tuple(reader.deserialize(raw, c.msgtype).position))
                  for c, t, raw in reader.messages() if c.topic == '/joint_states']
    # solver_node's rule, in bag time: a 30 Hz timer whose tick is taken by the first input at or
    # after it, drawing the latest state only when it differs from the one drawn last (the
    # fingers at rest in the holds are drawn once)
    period, first = 1e9 / 30.0, inputs[0][0]
    expected, drawn, n = [], None, 0
    for t, positions in inputs:
        if t < first + n * period:
            continue
        n = int((t - first) // period) + 1
        if positions != drawn:
            expected.append(t)
            drawn = positions
    assert times == expected
    assert len(expected) < (inputs[-1][0] - first) / period       # the holds drew nothing new
    compared = 0
    for _, array in markers:
        by = {(mk.ns, mk.id): mk for mk in array.markers}
        stamp = (array.markers[0].header.stamp.sec, array.markers[0].header.stamp.nanosec)
        if stamp in poses:      # solved ok: the cube sits at the published object pose
            pose = poses[stamp].pose
            cube = by['object', 0].pose
            # two computations (the marker's eqs. 21-22, the solver's): equal to a picometre
            assert (cube.position.x, cube.position.y) == pytest.approx(
                (pose.position.x, pose.position.y), abs=1e-12)
            assert (cube.orientation.z, cube.orientation.w) == pytest.approx(
                (pose.orientation.z, pose.orientation.w), abs=1e-12)
            compared += 1
        else:
            assert by['object', 0].action == DELETE
    assert compared > 0.8 * len(markers)


def test_marker_rate_zero_writes_no_markers(tmp_path):
    inp, out = tmp_path / 'in.mcap', tmp_path / 'out.mcap'
    make_swing_bag(inp, rate_hz=20.0, swings=1)
    params = tmp_path / 'p.yaml'
    params.write_text((ROOT / 'config' / 'softfinger.yaml').read_text()
                      + '\n/**/solver_node:\n  ros__parameters:\n    marker_rate: 0.0\n')
    summary = process_bag(inp, out, params_file=params)
    assert MARKER_TOPIC not in summary.written
    with AnyReader([out], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert MARKER_TOPIC not in {c.topic for c in reader.connections}
