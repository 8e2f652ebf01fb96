# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
softfinger animate: the figure drawn from a bag's markers holds the solver's geometry.

That geometry is written out here from the gripper (docs/model.md, "Frames and signs") -- not
from the marker builder.
"""
import math

import numpy as np
from PIL import Image
import pytest
from softfinger_ros.core.grasp_markers import MarkerStyle
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.logic.message_conversion import grasp_marker_bytes
from softfinger_ros.tools import animate
from softfinger_ros.tools.cli import main


GRIPPER = paper_gripper()
A, L = GRIPPER.fingertip.radius, GRIPPER.finger_length
W_FI, W_OBJ = GRIPPER.finger_spacing, GRIPPER.object_width
STYLE = MarkerStyle(object_height=0.045, object_depth=0.02)
R = math.radians


def swing_states():
    """Tracked states along phase 1 then phase 2 of the swing, ending tilted; and open fingers."""
    solver = QuasiStaticSolver(GRIPPER)
    path = [(R(8.0 * k / 10), R(8.0 * k / 10)) for k in range(11)]
    path += [(R(8.0 + 20.0 * k / 20), R(8.0 - 20.0 * k / 20)) for k in range(1, 21)]
    states = [solver.solve(r, l) for r, l in path]
    return [states[5], states[10], states[20], states[-1],
            QuasiStaticSolver(GRIPPER).solve(R(-5.0), R(-5.0))]


def write_marker_bag(path, states, topics=('/gripper/grasp_markers',)):
    with BagWriter(path) as bag:
        bag.add_topic('/joint_states', msg_schemas.JOINT_STATE)
        for topic in topics:
            bag.add_topic(topic, msg_schemas.MARKER_ARRAY)
        for k, state in enumerate(states):
            for topic in topics:
                bag.write(topic,
                          grasp_marker_bytes(GRIPPER, state, 1000 + k, 'gripper_base', STYLE),
                          1000 + k)


def expected_geometry(state):
    """Fingertip centres (eqs. 10-11) and the block's corners (eqs. 21-22), by hand."""
    o_r = np.array([W_FI - L * math.sin(state.theta_r), L * math.cos(state.theta_r)])
    o_l = np.array([L * math.sin(state.theta_l), L * math.cos(state.theta_l)])
    n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj)])
    t = np.array([-n[1], n[0]])
    centre = o_l + (A - state.d_l + 0.5 * W_OBJ) * n
    corners = [centre + sn * 0.5 * W_OBJ * n + st * 0.5 * STYLE.object_height * t
               for sn in (1, -1) for st in (1, -1)]
    return o_r, o_l, np.array(corners)


def drawn(ax, markers):
    artists = animate.draw_scene(ax, markers)
    return {a.get_gid(): a for a in artists}


def test_drawn_corners_and_fingertip_centres_are_the_solvers_geometry(tmp_path):
    import matplotlib.pyplot as plt
    states = swing_states()
    assert [s.status for s in states] == [GraspStatus.OK] * 4 + [GraspStatus.NO_CONTACT]
    assert abs(states[3].theta_obj) > R(1.0)            # the last grasp is visibly tilted
    bag = tmp_path / 'markers.mcap'
    write_marker_bag(bag, states)
    topic, arrays = animate.read_marker_arrays(bag)
    assert topic == '/gripper/grasp_markers' and len(arrays) == len(states)
    scene = animate.MarkerScene()
    for state, array in zip(states, arrays):
        scene.apply(array)
        fig, ax = plt.subplots()
        artists = drawn(ax, scene.markers.values())
        o_r, o_l, corners = expected_geometry(state)
        for gid, centre in (('fingertips/0/centre', o_r), ('fingertips/1/centre', o_l)):
            line = artists[gid]
            np.testing.assert_allclose([line.get_xdata()[0], line.get_ydata()[0]], centre,
                                       atol=1e-15)
        fingers = artists['fingers/0'].get_segments()
        np.testing.assert_allclose(fingers, [[[W_FI, 0.0], o_r], [[0.0, 0.0], o_l]], atol=1e-15)
        if state.status is GraspStatus.OK:
            xy = artists['object/0'].get_xy()[:4]            # the closed ring repeats the first
            for corner in corners:
                assert np.min(np.linalg.norm(xy - corner, axis=1)) < 1e-12, (corner, xy)
            # the flattened fingertip reaches the block's face and no further
            n = np.array([math.cos(state.theta_obj), math.sin(state.theta_obj)])
            centre = corners.mean(axis=0)
            left = np.concatenate([p.vertices for p in artists['fingertips/1'].get_paths()])
            assert ((left - centre) @ n).max() == pytest.approx(-0.5 * W_OBJ, abs=1e-9)
            assert 'summary/0' in artists and 'normal_forces/1' in artists
        else:                   # open fingers: the object and the arrows were deleted
            assert 'object/0' not in artists and 'normal_forces/0' not in artists
        plt.close(fig)


def test_cli_writes_the_gif_and_the_most_tilted_still(tmp_path, capsys):
    states = swing_states()
    bag = tmp_path / 'markers.mcap'
    write_marker_bag(bag, states)
    assert main(['animate', str(bag), '--out', str(tmp_path / 'pics')]) == 0
    gif, png = tmp_path / 'pics' / 'swing.gif', tmp_path / 'pics' / 'grasp.png'
    assert f'wrote {gif}' in capsys.readouterr().out
    with Image.open(gif) as image:
        assert image.n_frames == len(states)
    with Image.open(png) as image:
        assert image.size[0] > 300
    frames = animate._scenes(animate.read_marker_arrays(bag)[1])
    still = max(frames, key=animate._tilt)
    assert animate._tilt(still) == pytest.approx(abs(states[3].theta_obj), abs=1e-12)


def test_marker_topic_by_type_and_suffix(tmp_path, capsys):
    states = swing_states()[:2]
    two = tmp_path / 'two.mcap'
    write_marker_bag(two, states, topics=('/a/grasp_markers', '/b/grasp_markers'))
    assert main(['animate', str(two), '--out', str(tmp_path)]) == 1
    assert 'several (/a/grasp_markers, /b/grasp_markers): pass --topic' in capsys.readouterr().err
    topic, arrays = animate.read_marker_arrays(two, '/b/grasp_markers')
    assert topic == '/b/grasp_markers' and len(arrays) == 2
    other = tmp_path / 'other.mcap'
    write_marker_bag(other, states, topics=('/grasp_markers_debug',))   # suffix must be exact
    assert main(['animate', str(other), '--out', str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f'softfinger: error: {other}: grasp markers: none')
    assert err.count('\n') == 1


def test_a_chunk_written_twice_is_animated_in_log_time_order_with_a_warning(tmp_path, capsys):
    from test_bag_plot import _with_a_chunk_twice
    states = swing_states() * 40                 # 200 arrays of ~29 kB: several 1 MiB chunks
    bag = tmp_path / 'markers.mcap'
    write_marker_bag(bag, states)
    doubled = tmp_path / 'doubled.mcap'
    assert _with_a_chunk_twice(bag, doubled) >= 3
    # every 20th array drawn: the order and the warning come from reading them all
    assert main(['animate', str(doubled), '--out', str(tmp_path / 'pics'), '--every', '20']) == 0
    err = capsys.readouterr().err
    assert err.count('\n') == 1
    assert err.startswith(f'softfinger animate: warning: {doubled}: /gripper/grasp_markers goes '
                          'back in time (e.g. a chunk written twice): drawn in log-time order, ')
    _, arrays = animate.read_marker_arrays(doubled)
    _, original = animate.read_marker_arrays(bag)
    assert len(arrays) == len(original) == len(states)
    assert [a.markers[0].header.stamp.nanosec for a in arrays] == \
        [a.markers[0].header.stamp.nanosec for a in original]
    capsys.readouterr()


@pytest.mark.parametrize('value', [math.nan, math.inf])
def test_a_non_finite_marker_is_an_error_naming_the_file(tmp_path, capsys, value):
    from mcap_ros2.writer import Writer as Ros2Writer
    from softfinger_ros.io.bag_reader import BagReader
    bag = tmp_path / 'markers.mcap'
    write_marker_bag(bag, swing_states()[:3])
    with BagReader(bag) as reader:
        [channel] = [c for c in reader.all_channels() if c.type_name == msg_schemas.MARKER_ARRAY]
    arrays = animate.read_marker_arrays(bag)[1]
    arrays[2].markers[3].pose.position.y = value         # the object of the third message
    bad = tmp_path / 'bad.mcap'
    with open(bad, 'wb') as f:          # re-encoded by mcap-ros2-support's public writer
        writer = Ros2Writer(f)
        schema = writer.register_msgdef(msg_schemas.MARKER_ARRAY, channel.schema.data.decode())
        for k, array in enumerate(arrays):
            writer.write_message('/grasp_markers', schema, array, log_time=1000 + k,
                                 publish_time=1000 + k)
        writer.finish()
    assert main(['animate', str(bad), '--out', str(tmp_path / 'pics')]) == 1
    err = capsys.readouterr().err
    marker = arrays[2].markers[3]
    assert err == (f'softfinger: error: {bad}: /grasp_markers at log time 1002 ns: marker '
                   f'{marker.ns}/{marker.id} has a non-finite pose, scale or point\n')
    assert not (tmp_path / 'pics').exists() or not list((tmp_path / 'pics').iterdir())
