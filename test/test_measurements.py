# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Measurements: the WrenchStamped codec, stamp matching, reading the messages, the residual monitor.

The codec against mcap-ros2-support's generic one and rclpy; nearest-stamp matching against a
brute-force search; the monitor fed in every order the middleware may deliver.
"""
import math

from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
import numpy as np
import pytest
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.measurements import (match_nearest, MeasurementConfig,
                                               MeasurementRejected, pose_sample,
                                               predicted_observables, wrench_sample)
from softfinger_ros.logic.residual_status import ResidualMonitor, ResidualThresholds
from softfinger_ros.logic.solver_pipeline import JointMapping
from softfinger_ros.logic.status_reporting import ERROR, OK, STALE, WARN
from test_joint_statics import _solve


R = math.radians
DEFAULTS = {s.name: s.default for s in parameter_specs.STABILITY_PARAMETERS}


def _config(**values):
    return MeasurementConfig.from_values(dict(DEFAULTS, **values))


def _wrench(stamp_ns, frame, force):
    return cdr.WrenchStamped(cdr.Header(cdr.Time(*divmod(stamp_ns, 10**9)), frame),
                             cdr.Wrench(cdr.Vector3(*force), cdr.Vector3(0.5, -0.25, 0.125)))


def test_wrench_stamped_matches_the_generic_codec_and_rclpy():
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message

    name = msg_schemas.WRENCH_STAMPED
    text = msg_schemas.definition(name)
    encode, decode = serialize_dynamic(name, text)[name], generate_dynamic(name, text)[name]
    for frame in ('', 'right_sensor', 'abc'):       # every padding before the doubles
        ours = cdr.encode_wrench_stamped(_wrench(5 * 10**9 + 6, frame, (1.5, -2.0, 3.25)))
        assert ours == encode({'header': {'stamp': {'sec': 5, 'nanosec': 6}, 'frame_id': frame},
                               'wrench': {'force': {'x': 1.5, 'y': -2.0, 'z': 3.25},
                                          'torque': {'x': 0.5, 'y': -0.25, 'z': 0.125}}})
        assert cdr.decode_wrench_stamped(ours) == _wrench(5 * 10**9 + 6, frame, (1.5, -2.0, 3.25))
        assert decode(ours).wrench.torque.z == 0.125
        msg = deserialize_message(ours, WrenchStamped)
        assert msg.header.frame_id == frame and msg.wrench.force.z == 3.25
        assert cdr.decode_wrench_stamped(serialize_message(msg)).wrench.force.y == -2.0
    with pytest.raises(cdr.CdrError, match='malformed geometry_msgs/msg/WrenchStamped'):
        cdr.decode_wrench_stamped(ours[:30])


def test_nearest_stamp_within_the_tolerance_or_none():
    rng = np.random.default_rng(3)
    reference = np.concatenate([np.arange(0, 10**9, 10**7), np.arange(3 * 10**8, 5 * 10**8, 10**7)
                                + 1])                  # a restart: stamps go back
    stamps = rng.integers(-2 * 10**7, 11 * 10**8, 500)
    got = match_nearest(reference, stamps, 4_900_000)
    for stamp, index in zip(stamps.tolist(), got.tolist()):
        distance = np.abs(reference - stamp)
        if distance.min() <= 4_900_000:
            assert index >= 0 and distance[index] == distance.min()
        else:
            assert index == -1
    # 4.9 ms away is matched, 5.1 ms is not (the default tolerance is 5 ms)
    assert match_nearest([10**9], [10**9 + 4_900_000, 10**9 + 5_100_000],
                         _config().stamp_tolerance_ns).tolist() == [0, -1]


def test_pose_wrench_and_their_rejections():
    config = _config(marker_offset=[0.01, 0.0, R(2.0)], right_wrench_axis='-y',
                     right_wrench_frame='right_sensor')
    yaw = R(30.0)
    pose = cdr.PoseStamped(cdr.Header(cdr.Time(1, 5), 'gripper_base'), cdr.Pose(
        cdr.Point(0.035, 0.05, 0.001),
        cdr.Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))))
    stamp, (theta, x, y) = pose_sample(pose, config)
    assert stamp == 10**9 + 5 and theta == pytest.approx(R(32.0))
    assert (x, y) == pytest.approx((0.035 + 0.01 * math.cos(yaw), 0.05 + 0.01 * math.sin(yaw)))
    with pytest.raises(MeasurementRejected, match="frame 'camera', expected 'gripper_base'"):
        pose_sample(pose._replace(header=cdr.Header(cdr.Time(1, 5), 'camera')), config)
    assert wrench_sample(_wrench(7, 'right_sensor', (1.0, -20.0, 3.0)), 0, config) == (7, 20.0)
    with pytest.raises(MeasurementRejected, match='right wrench in frame'):
        wrench_sample(_wrench(7, 'other', (1.0, -20.0, 3.0)), 0, config)
    with pytest.raises(ValueError, match='right_wrench_axis must be one of'):
        _config(right_wrench_axis='up')
    with pytest.raises(ValueError, match='must differ'):
        _config(pose_topic='/a', left_wrench_topic='/a')


def _state(right_deg=10.0, left_deg=6.0):
    return _solve(paper_gripper(), R(right_deg), R(left_deg))[1]


def test_monitor_matches_in_any_order_and_counts_the_rest():
    clock = [0]
    monitor = ResidualMonitor(_config(pose_topic='/pose', use_effort=True),
                              ResidualThresholds(), clock=lambda: clock[0])
    mapping = JointMapping(left_sign=-1)
    state = _state()
    predicted = predicted_observables(paper_gripper(), mapping, state)
    base = 10**9
    # a pose stamped 3 ms after its JointState, arriving before the solver's output
    monitor.add_measurement('pose', base + 3_000_000,
                            (predicted['orientation'][0] + R(2.0), *predicted['position']))
    monitor.add_reference(base)
    monitor.add_reference(base + 10_000_000)     # the next JointState: no nearer one can come
    assert monitor.counts['pose']['matched'] == 0                 # waits for the prediction
    monitor.add_prediction(base, predicted)
    monitor.resolve()
    assert monitor.counts['pose']['matched'] == 1
    # an effort in the driver's convention: the left joint's sign is -1
    effort = mapping.efforts(*_torques(state))
    monitor.add_measurement('effort', base + 10_000_000, effort)
    monitor.add_prediction(base + 10_000_000, predicted)
    monitor.add_reference(base + 20_000_000)
    monitor.resolve()
    assert monitor.counts['effort']['matched'] == 1
    # 8 ms from every JointState: unmatched, never paired with the nearest anyway
    monitor.add_measurement('pose', base + 28_000_000, (0.0, 0.0, 0.0))
    monitor.add_reference(base + 40_000_000)
    monitor.resolve()
    assert monitor.counts['pose']['unmatched'] == 1
    report = monitor.check()
    values = dict(report.values)
    assert report.level == WARN and 'orientation error 2 deg RMS' in report.message
    assert float(values['orientation error RMS [deg]']) == pytest.approx(2.0, abs=1e-9)
    assert float(values['torque error RMS [N m]']) == pytest.approx(0.0, abs=1e-12)
    assert values['pose unmatched'] == '1' and values['effort matched'] == '1'
    # a measurement whose JointState's output never comes waits at most 1 s
    monitor.add_measurement('pose', base + 40_000_000, (0.0, 0.0, 0.0))
    monitor.add_reference(base + 60_000_000)
    clock[0] += 1_500_000_000
    monitor.resolve()
    assert monitor.counts['pose']['without prediction'] == 1
    # and the window forgets the old errors; 1.5 s after the last measurement is silence
    report = monitor.check()
    assert report.level == STALE and report.message.startswith('no measurement for 1.5 s'), \
        report.message
    monitor.add_measurement('pose', base + 60_000_000, (0.0, 0.0, 0.0))
    monitor.add_prediction(base + 60_000_000, None)         # the solver found no grasp
    monitor.add_reference(base + 80_000_000)
    assert monitor.check().message.startswith('no grasp to compare with')


def _torques(state):
    from softfinger_ros.core.joint_statics import joint_torques
    return joint_torques(paper_gripper(), state)


@pytest.mark.parametrize('offset_deg, level', [(0.5, OK), (2.0, WARN), (4.0, ERROR)])
def test_monitor_levels_follow_the_thresholds(offset_deg, level):
    monitor = ResidualMonitor(_config(pose_topic='/pose'), ResidualThresholds(),
                              clock=lambda: 0)
    predicted = predicted_observables(paper_gripper(), JointMapping(), _state())
    for i in range(20):
        stamp = 10**9 + i * 10**7
        monitor.add_prediction(stamp, predicted)
        monitor.add_measurement('pose', stamp + 1_000_000,
                                (predicted['orientation'][0] + R(offset_deg),
                                 *predicted['position']))
    monitor.add_reference(10**9 + 30 * 10**7)
    assert monitor.check().level == level


def test_without_measurement_topics_the_status_says_so_at_ok():
    report = ResidualMonitor(_config(), ResidualThresholds()).check()
    assert report.level == OK and report.message.startswith('no measurement topics')


def test_monitor_forgets_the_stamps_of_a_run_that_restarted():
    monitor = ResidualMonitor(_config(pose_topic='/pose'), ResidualThresholds(), clock=lambda: 0)
    mapping = JointMapping()
    old = predicted_observables(paper_gripper(), mapping, _state(14.0, 2.0))
    new = predicted_observables(paper_gripper(), mapping, _state())
    for i in range(1000):                   # a first run, 3 ms off the replay's stamps
        monitor.add_prediction(10**9 + 3_000_000 + i * 10**7, old)
    monitor.add_prediction(10**9, new)      # the bag played again from its start
    monitor.add_measurement('pose', 10**9 + 2_000_000, (new['orientation'][0] + R(2.0),
                                                        *new['position']))
    assert monitor.counts['pose']['matched'] == 0   # waits for this run's next JointState
    monitor.add_prediction(10**9 + 10**7, new)
    monitor.resolve()
    assert monitor.counts['pose']['matched'] == 1
    values = dict(monitor.check().values)
    assert float(values['orientation error RMS [deg]']) == pytest.approx(2.0, abs=1e-9)


def _feed(monitor, clock, predicted, offset, first, count):
    """Feed ``count`` poses 10 ms of clock apart, ``offset`` [rad] off the prediction."""
    for i in range(first, first + count):
        stamp = 10**9 + i * 10**7
        clock[0] = i * 10**7
        monitor.add_prediction(stamp, predicted)
        monitor.add_measurement('pose', stamp + 1_000_000,
                                (predicted['orientation'][0] + offset, *predicted['position']))
        monitor.add_reference(stamp + 10**7)


def test_silence_is_stale_and_an_error_stays_until_a_window_with_data_clears_it():
    """Issue 25 section 3: never OK without measurements, an ERROR is not forgotten."""
    clock = [0]
    monitor = ResidualMonitor(_config(pose_topic='/pose'), ResidualThresholds(window=1.0),
                              clock=lambda: clock[0])
    first = monitor.check()
    assert first.level == STALE and first.message.startswith('no measurement yet'), first.message
    predicted = predicted_observables(paper_gripper(), JointMapping(), _state())
    _feed(monitor, clock, predicted, R(0.2), 0, 150)
    assert monitor.check().level == OK
    _feed(monitor, clock, predicted, R(5.0), 150, 150)      # 1.5 s of a 5 deg error: ERROR
    error = monitor.check()
    assert error.level == ERROR and 'orientation error 5 deg RMS (ERROR above 3 deg)' in \
        error.message
    stopped = clock[0]
    for late_ms in (500, 1_100, 3_200, 60_000):             # the tracker stopped
        clock[0] = stopped + late_ms * 1_000_000
        report = monitor.check()
        assert report.level == ERROR, (late_ms, report.message)
        assert 'orientation error 5 deg RMS' in report.message
    assert f'no measurement for {60.0:.1f} s' in report.message
    _feed(monitor, clock, predicted, R(0.2), 10_000, 150)  # a window with data clears it
    assert monitor.check().level == OK
    clock[0] += 3_200_000_000                               # silence after OK: STALE
    stale = monitor.check()
    assert stale.level == STALE and stale.message.startswith('no measurement for 3.2 s'), \
        stale.message
    # a WARN is not kept: silence after it is STALE as well
    _feed(monitor, clock, predicted, R(2.0), 20_000, 150)
    assert monitor.check().level == WARN
    clock[0] += 1_200_000_000
    assert monitor.check().level == STALE


def _pose_monitor(window=1.0, **config):
    clock = [0]
    monitor = ResidualMonitor(_config(pose_topic='/pose', **config),
                              ResidualThresholds(window=window), clock=lambda: clock[0])
    return monitor, clock, predicted_observables(paper_gripper(), JointMapping(), _state())


def test_the_status_rms_is_a_root_mean_square_not_the_mean():
    """Issue 29 section 3: +-2 deg alternating has mean 0 and RMS 2 deg (WARN above 1 deg)."""
    monitor, clock, predicted = _pose_monitor()
    for i in range(40):
        stamp = 10**9 + i * 10**7
        monitor.add_prediction(stamp, predicted)
        monitor.add_measurement('pose', stamp + 10**6, (predicted['orientation'][0]
                                                        + R(2.0) * (-1) ** i,
                                                        *predicted['position']))
        monitor.add_reference(stamp + 10**7)
    report = monitor.check()
    values = dict(report.values)
    assert float(values['orientation error RMS [deg]']) == pytest.approx(2.0, rel=1e-9)
    assert float(values['orientation error mean [deg]']) == pytest.approx(0.0, abs=1e-9)
    assert report.level == WARN


def test_the_window_is_in_seconds():
    """Errors resolved 0.9 s ago are in a 1 s window, those 1.1 s ago are not."""
    monitor, clock, predicted = _pose_monitor(window=1.0)
    for i, offset in enumerate((R(5.0), R(2.0))):     # first 5 deg (ERROR), then 2 deg
        clock[0] = i * 200_000_000                      # resolved at 0 s and at 0.2 s
        stamp = 10**9 + i * 10**7
        monitor.add_prediction(stamp, predicted)
        monitor.add_measurement('pose', stamp, (predicted['orientation'][0] + offset,
                                                *predicted['position']))
        monitor.add_reference(stamp + 10**7)
        monitor.resolve()
    clock[0] = 900_000_000
    values = dict(monitor.check().values)
    assert values['orientation error samples'] == '2'
    assert float(values['orientation error max [deg]']) == pytest.approx(5.0)
    clock[0] = 1_100_000_000                            # the 5 deg one is 1.1 s old
    values = dict(monitor.check().values)
    assert values['orientation error samples'] == '1'
    assert float(values['orientation error max [deg]']) == pytest.approx(2.0)


def test_efforts_are_divided_by_their_scale():
    """A driver reporting 2 units per N m: 2 x (torque + 0.1 N m) is a 0.1 N m error."""
    clock = [0]
    monitor = ResidualMonitor(_config(use_effort=True, right_effort_scale=2.0,
                                      left_effort_scale=-4.0),
                              ResidualThresholds(), clock=lambda: clock[0])
    predicted = predicted_observables(paper_gripper(), JointMapping(), _state())
    tau_r, tau_l = predicted['effort']
    monitor.add_prediction(10**9, predicted)
    monitor.add_measurement('effort', 10**9, (2.0 * (tau_r + 0.1), -4.0 * (tau_l - 0.1)))
    monitor.add_reference(10**9 + 10**7)
    values = dict(monitor.check().values)
    assert float(values['torque error RMS [N m]']) == pytest.approx(0.1, rel=1e-9)
    assert float(values['torque error mean [N m]']) == pytest.approx(0.0, abs=1e-9)


def test_a_measurement_exactly_the_tolerance_away_is_matched():
    """The tolerance includes its boundary, live and offline: 5 ms matched, 5 ms + 1 ns not."""
    tolerance = _config().stamp_tolerance_ns
    assert match_nearest([10**9], [10**9 + tolerance, 10**9 - tolerance,
                                   10**9 + tolerance + 1], tolerance).tolist() == [0, 0, -1]
    monitor, clock, predicted = _pose_monitor()
    monitor.add_prediction(10**9, predicted)
    for stamp in (10**9 + tolerance, 10**9 - tolerance, 10**9 + tolerance + 1):
        monitor.add_measurement('pose', stamp, (predicted['orientation'][0],
                                                *predicted['position']))
    monitor.add_reference(10**9 + 10**8)
    monitor.resolve()
    assert monitor.counts['pose']['matched'] == 2
    assert monitor.counts['pose']['unmatched'] == 1


@pytest.mark.parametrize('yaw, pitch, roll', [(30.0, 20.0, 15.0), (-120.0, -25.0, 30.0),
                                              (170.0, 10.0, -40.0)])
def test_the_yaw_of_a_tilted_quaternion_is_where_its_x_axis_points(yaw, pitch, roll):
    """A tracker's tilt out of the plane: the yaw is where the object's x axis points."""
    from scipy.spatial.transform import Rotation
    qx, qy, qz, qw = Rotation.from_euler('ZYX', [yaw, pitch, roll], degrees=True).as_quat()
    msg = cdr.PoseStamped(cdr.Header(cdr.Time(1, 0), 'gripper_base'),
                          cdr.Pose(cdr.Point(0.01, 0.06, 0.0), cdr.Quaternion(qx, qy, qz, qw)))
    _, (theta, x, y) = pose_sample(msg, _config())
    axis = Rotation.from_quat([qx, qy, qz, qw]).apply([1.0, 0.0, 0.0])
    assert theta == pytest.approx(math.atan2(axis[1], axis[0]), abs=1e-12)
    assert theta == pytest.approx(R(yaw), abs=1e-12)
    assert (x, y) == pytest.approx((0.01, 0.06), abs=1e-15)
