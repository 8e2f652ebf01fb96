# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The live nodes against measurements: solver_node's predicted_effort, stability_node's residual.

solver_node and stability_node run as their console scripts; this test's node is the driver and
the camera, publishing the finger JointStates and the object's measured pose over DDS, and reads
``predicted_effort`` and ``/diagnostics``. The expected values come from the core's energy with
the object held (a finite difference) and the core's own tracking, not from the nodes.
"""
import math
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import pytest
from sensor_msgs.msg import JointState
from softfinger_ros.core.gripper import GraspStatus, QuasiStaticSolver
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.sensor_model import object_centre
from softfinger_ros.logic.message_conversion import ns_to_stamp, stamp_to_ns
from softfinger_ros.logic.status_reporting import ERROR, OK, STALE, WARN
from test_nodes_processes import Script
from test_sensor_model import held_gradient


R = math.radians
BASE = 1_765_000_000 * 10**9


def _angles(i: int) -> tuple[float, float]:
    """Return the i-th model closing angles of a slow swing around the 8 deg grasp."""
    swing = R(6.0) * math.sin(2 * math.pi * i / 200.0)
    return R(8.0) + swing, R(8.0) - swing


def _joint_state(stamp_ns, positions):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = ['right_finger_joint', 'left_finger_joint']
    msg.position = [float(p) for p in positions]
    return msg


def test_predicted_effort_is_the_held_energys_derivative_in_the_drivers_convention(ros,
                                                                                   tmp_path):
    # a mirrored left joint with an offset: position = offset + sign * theta
    solver = Script(tmp_path, 'solver_node', '--ros-args', '-r', '__ns:=/effort', '-p',
                    'left_sign:=-1', '-p', 'left_offset:=0.25', '-p', 'marker_rate:=0.0')
    node = ros.node('driver')
    pub = node.create_publisher(JointState, '/effort/joint_states', 1000)
    efforts, heard = [], []
    sub = node.create_subscription(JointState, '/effort/predicted_effort', efforts.append, 1000)
    node.create_subscription(JointState, '/effort/fingertip_displacements', heard.append, 1000)
    try:
        solver.wait_for('subscribes ')
        ros.wait_matched(pub, sub, timeout=30.0)
        # the solver's best-effort subscription matches a little after this publisher does:
        # open fingers until it answers (no predicted_effort for them)
        for k in range(600):
            pub.publish(_joint_state(BASE - 10**9 + k, (R(-2.0), 0.25 + R(2.0))))
            if ros.spin_until(lambda: heard, timeout=0.05):
                break
        assert heard and not efforts
        core = QuasiStaticSolver(paper_gripper())
        states = {}
        for i in range(-5, 120):        # open fingers first: no predicted_effort for them
            theta_r, theta_l = _angles(i) if i >= 0 else (R(-2.0), R(-2.0))
            states[BASE + i * 10**7] = core.solve(theta_r, theta_l)
            pub.publish(_joint_state(BASE + i * 10**7, (theta_r, 0.25 - theta_l)))
        assert ros.spin_until(lambda: len(efforts) >= 120, timeout=30.0), len(efforts)
    finally:
        assert solver.stop(signal.SIGINT) == 0
    assert len(efforts) == 120 and all(
        states[stamp_to_ns(m.header.stamp)].status is GraspStatus.OK for m in efforts)
    for msg in efforts[::10]:
        state = states[stamp_to_ns(msg.header.stamp)]
        tau_r, tau_l = held_gradient(paper_gripper(), state)
        assert msg.name == ['right_finger_joint', 'left_finger_joint']
        assert list(msg.position) == [] and msg.header.frame_id == 'gripper_base'
        assert msg.effort[0] == pytest.approx(tau_r, rel=1e-6)
        assert msg.effort[1] == pytest.approx(-tau_l, rel=1e-6)      # the mirrored joint
        assert tau_r > 2.0 and tau_l > 2.0                           # about 49 N x 51 mm


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


class Rig:
    """This test's driver and camera: a JointState every 10 ms, each pose 2 ms after it."""

    def __init__(self, ros, namespace):
        self.ros, self.node = ros, ros.node('rig')
        self.js = self.node.create_publisher(JointState, f'{namespace}/joint_states', 100)
        self.camera = self.node.create_publisher(PoseStamped, '/rig_camera/pose', 100)
        self.statuses, self.history = {}, []
        self.camera_on = True        # the tracker publishes
        self.sub = self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                                 self._on_diagnostics, 100)
        self.core = QuasiStaticSolver(paper_gripper())
        self.i = 0
        self.offset = 0.0            # [rad] added to the measured orientation
        self.node.create_timer(0.01, self._tick)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.statuses[status.name] = status
            self.history.append((status.name, status.level, status.message))

    def _tick(self):
        stamp = BASE + self.i * 10**7
        theta_r, theta_l = _angles(self.i)
        state = self.core.solve(theta_r, theta_l)
        self.js.publish(_joint_state(stamp, (theta_r, theta_l)))
        x, y = object_centre(paper_gripper(), theta_r, theta_l, state.theta_obj, state.d_l)
        pose = PoseStamped()
        pose.header.stamp = ns_to_stamp(stamp + 2_000_000)
        pose.header.frame_id = 'gripper_base'
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        yaw = state.theta_obj + self.offset
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        if self.camera_on:
            self.camera.publish(pose)
        self.i += 1

    def wait_level(self, name, level, text, timeout=60.0):
        """Return the named status once it has ``level`` and ``text`` in its message."""
        def reached():
            status = self.statuses.get(name)
            return status is not None and status.level == level and text in status.message
        assert self.ros.spin_until(reached, timeout), self.statuses.get(name)
        return self.statuses[name]


def test_model_residual_follows_the_measured_pose_and_says_when_there_is_nothing(ros, tmp_path):
    common = ['-p', 'marker_rate:=0.0']
    solver = Script(tmp_path, 'solver_node', '--ros-args', '-r', '__ns:=/live', *common)
    measured = Script(tmp_path, 'stability_node', '--ros-args', '-r', '__ns:=/live', '-p',
                      'pose_topic:=/rig_camera/pose', '-p', 'residual_window:=0.5', '-p',
                      'diagnostics_rate:=5.0')
    plain = Script(tmp_path, 'stability_node', '--ros-args', '-r', '__ns:=/plain')
    scripts = (solver, measured, plain)
    try:
        for script in scripts:
            script.wait_for('subscribes ')
        assert '/rig_camera/pose' in measured.text()
        rig = Rig(ros, '/live')
        name = 'live/stability_node: model residual'
        ok = rig.wait_level(name, OK, 'orientation error 0 deg RMS')
        values = _values(ok)
        assert 'over the last 0.5 s' in ok.message and int(values['pose matched']) > 0
        assert float(values['orientation error RMS [deg]']) < 1e-6
        assert float(values['position error RMS [mm]']) < 1e-6
        rig.offset = R(2.0)                       # WARN above 1 deg
        rig.wait_level(name, WARN, 'orientation error 2 deg RMS (WARN above 1 deg)')
        rig.offset = R(5.0)                       # ERROR above 3 deg
        error = rig.wait_level(name, ERROR, 'orientation error 5 deg RMS (ERROR above 3 deg)')
        assert float(_values(error)['orientation error mean [deg]']) == pytest.approx(5.0)
        # the tracker stops: the ERROR stays, and says for how long nothing came
        seen = len(rig.history)
        rig.camera_on = False
        rig.wait_level(name, ERROR, 'no measurement for ')
        held = rig.wait_level(name, ERROR, 'no measurement for 2.', timeout=60.0)
        assert 'orientation error 5 deg RMS (ERROR above 3 deg)' in held.message
        after = [(lv, m) for n, lv, m in rig.history[seen:] if n == name]
        assert len(after) >= 5 and all(lv == ERROR for lv, _ in after), after
        rig.offset, rig.camera_on = 0.0, True           # a window with data clears it
        rig.wait_level(name, OK, 'orientation error 0 deg RMS')
        rig.camera_on = False                           # silence after OK is STALE
        stale = rig.wait_level(name, STALE, 'no measurement for ')
        assert '(pose on /rig_camera/pose)' in stale.message, stale.message
        rig.camera_on = True
        rig.wait_level(name, OK, 'orientation error 0 deg RMS')
        assert ros.spin_until(lambda: 'plain/stability_node: model residual' in rig.statuses,
                              timeout=30.0)
        nothing = rig.statuses['plain/stability_node: model residual']
        assert nothing.level == OK and nothing.message.startswith('no measurement topics')
    finally:
        codes = [script.stop(signal.SIGINT) for script in scripts]
    assert codes == [0, 0, 0]


def test_residual_parameters_are_checked_and_a_change_takes_effect(ros):
    from rclpy.parameter import Parameter
    from softfinger_ros.nodes.stability_node import StabilityNode

    node = ros.add(StabilityNode(context=ros.context, namespace='/params'))
    for param, reason in ((Parameter('residual_warn_force', value=5.0),
                           'residual_warn_force (5.0) must not exceed residual_error_force'),
                          (Parameter('right_wrench_axis', value='up'),
                           'right_wrench_axis must be'),
                          (Parameter('marker_offset', value=[0.0, 0.0]), '3 finite elements'),
                          (Parameter('stamp_tolerance', value=-1.0), 'stamp_tolerance')):
        result = node.set_parameters([param])[0]
        assert not result.successful and reason in result.reason, result.reason
    assert node.describe_parameter('pose_topic').read_only
    assert node.set_parameters([Parameter('residual_window', value=2.5)])[0].successful
    [status] = [s for s in node.evaluate().status if s.name.endswith('model residual')]
    assert status.message.startswith('no measurement topics')
    assert node.residuals.thresholds.window == 2.5
