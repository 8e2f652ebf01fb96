# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The manipulation loop in-process: gripper_sim + solver_node + manipulation_node.

What is checked comes from solver_node's outputs (what the gripper really did), not the planner's
prediction: the achieved orientation and force, against the goals.
"""
import math
from pathlib import Path

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, QuaternionStamped
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.message_conversion import (quaternion_about_z, stamp_to_ns,
                                                     yaw_from_quaternion)
from softfinger_ros.logic.solver_pipeline import JointMapping
from softfinger_ros.nodes.gripper_sim import GripperSim
from softfinger_ros.nodes.manipulation_node import ManipulationNode
from softfinger_ros.nodes.solver_node import SolverNode
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


STATUS = 'manipulation_node: manipulation'
TIMEOUT = 60.0


class Loop:
    """The three nodes and a probe that sends goals and records solver outputs and statuses."""

    def __init__(self, ros, mapping=(), sim=True, sim_params=(), divergence_timeout=0.5):
        params = [Parameter(k, value=v) for k, v in mapping]
        self.ros = ros
        self.sim = ros.add(GripperSim(context=ros.context, parameter_overrides=params + [
            Parameter(k, value=v) for k, v in sim_params])) if sim else None
        self.solver = ros.add(SolverNode(context=ros.context, parameter_overrides=params))
        self.manip = ros.add(ManipulationNode(context=ros.context, parameter_overrides=params + [
            Parameter('max_joint_velocity', value=1.0), Parameter('publish_rate', value=20.0),
            Parameter('divergence_timeout', value=divergence_timeout)]))
        probe = ros.node('probe')
        self.orientation = probe.create_publisher(QuaternionStamped, 'orientation_goal', 10)
        self.force = probe.create_publisher(Float64, 'grasp_force_goal', 10)
        self.poses, self.disps, self.statuses, self.trajectories = [], [], [], []
        probe.create_subscription(PoseStamped, 'object_pose', self.poses.append, 100)
        probe.create_subscription(JointState, 'fingertip_displacements', self.disps.append, 100)
        probe.create_subscription(JointTrajectory, 'joint_trajectory',
                                  self.trajectories.append, 10)
        probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.probe = probe
        ros.wait_matched(self.orientation, self.force, timeout=TIMEOUT)
        # the driver (and this probe) subscribe to joint_trajectory: a trajectory published
        # before discovery matched them would be lost (volatile)
        assert ros.spin_until(lambda: self.manip.traj_pub.get_subscription_count()
                              >= (2 if sim else 1), TIMEOUT)
        assert ros.spin_until(lambda: self.manip.loop.angles is not None or not sim, TIMEOUT)

    def _on_diag(self, msg):
        for s in msg.status:
            if s.name == STATUS:
                self.statuses.append(s)

    def value(self, key, status=None):
        status = status or self.statuses[-1]
        return next(kv.value for kv in status.values if kv.key == key)

    manip_goals_sent = 0

    def send_force(self, newtons):
        self.manip_goals_sent += 1
        self.force.publish(Float64(data=float(newtons)))

    def send_orientation(self, degrees, frame='gripper_base'):
        self.manip_goals_sent += 1
        msg = QuaternionStamped()
        msg.header.frame_id = frame
        q = msg.quaternion
        q.x, q.y, q.z, q.w = quaternion_about_z(math.radians(degrees))
        self.orientation.publish(msg)

    def wait_state(self, state, after=0):
        """Wait for ``state`` in a status about the goal sent last (its ``goal number``)."""
        number = str(self.manip_goals_sent)
        ok = self.ros.spin_until(lambda: any(self.value('state', s) == state
                                             and self.value('goal number', s) == number
                                             for s in self.statuses[after:]), TIMEOUT)
        assert ok, f'never {state}; last: {self.statuses[-1].message if self.statuses else None}'

    def wait_goal(self, outcome, after=0):
        """Wait for the goal sent last to be ``outcome`` (the status's ``goal``)."""
        number = str(self.manip_goals_sent)
        ok = self.ros.spin_until(lambda: any(self.value('goal', s) == outcome
                                             and self.value('goals received', s) == number
                                             for s in self.statuses[after:]), TIMEOUT)
        assert ok, f'never {outcome}; last: {self.statuses[-1].message if self.statuses else None}'

    def wait_message(self, text, after=0):
        number = str(self.manip_goals_sent)
        ok = self.ros.spin_until(lambda: any(text in s.message
                                             and self.value('goals received', s) == number
                                             for s in self.statuses[after:]), TIMEOUT)
        assert ok, f'never {text!r}; last: {self.statuses[-1].message if self.statuses else None}'

    def settle(self):
        """
        Wait for the driver to stop; return the achieved (theta_obj [deg], force [N]).

        After the driver has stopped, wait until solver_node has published the outputs of a joint
        state sampled after that; the achieved values are taken from them.
        """
        if self.sim is not None:
            assert self.ros.spin_until(lambda: self.sim.trajectory is None, TIMEOUT)
        after = self.probe.get_clock().now().nanoseconds
        assert self.ros.spin_until(lambda: self.poses and self.disps
                                   and stamp_to_ns(self.poses[-1].header.stamp) > after
                                   and self.disps[-1].header.stamp == self.poses[-1].header.stamp,
                                   TIMEOUT)
        pose, disp = self.poses[-1], self.disps[-1]
        return (math.degrees(yaw_from_quaternion(*[getattr(pose.pose.orientation, a)
                                                   for a in 'xyzw'])),
                disp.effort[0])

    def mark(self):
        return len(self.statuses)


def _grasp_and_turn(loop, degrees=1.0, force=30.0):
    m = loop.mark()
    loop.send_force(force)
    loop.wait_state('reached', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(0.0, abs=1e-3) and f == pytest.approx(force, rel=2e-3)
    m = loop.mark()
    loop.send_orientation(degrees)
    loop.wait_state('reached', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(degrees, abs=1e-3)
    assert f == pytest.approx(force, rel=2e-3)


def test_grasp_then_orientation_goals_are_reached(ros):
    loop = Loop(ros)
    _grasp_and_turn(loop, 1.0)
    m = loop.mark()
    loop.send_orientation(-1.0)
    loop.wait_state('reached', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(-1.0, abs=1e-3) and f == pytest.approx(30.0, rel=2e-3)
    last = loop.statuses[-1]
    assert float(loop.value('predicted theta_obj [rad]', last)) == pytest.approx(
        math.radians(-1.0), abs=1e-9)
    low, high = (float(loop.value(f'reachable theta_obj {k} [rad]', last)) for k in ('min', 'max'))
    # about +-2 deg (docs/model.md, "Manipulation range")
    assert low < math.radians(-2.0) and high > math.radians(2.0)


def test_loop_with_the_driver_at_1_khz(ros):
    # generous timeout: one single-threaded executor runs all nodes and the 1 kHz stream
    loop = Loop(ros, sim_params=(('publish_rate', 1000.0),), divergence_timeout=10.0)
    _grasp_and_turn(loop, -1.5)
    assert all(loop.value('state', s) != 'diverged' for s in loop.statuses)


def test_unreachable_goal_and_other_frame_are_refused_and_change_nothing(ros):
    loop = Loop(ros)
    _grasp_and_turn(loop, 0.5)
    n_traj = len(loop.trajectories)
    m = loop.mark()
    loop.send_orientation(10.0)
    loop.wait_goal('refused', m)
    status = next(s for s in loop.statuses[m:] if loop.value('goal', s) == 'refused'
                  and loop.value('goals received', s) == str(loop.manip_goals_sent))
    assert status.level == b'\x01'
    assert 'outside the reachable range' in status.message and '+10.000 deg' in status.message
    high = float(loop.value('reachable theta_obj max [rad]', status))
    assert math.radians(2.0) < high < math.radians(10.0)
    m = loop.mark()
    loop.send_orientation(1.0, frame='world')
    loop.wait_message("orientation goal in frame 'world', expected 'gripper_base'", m)
    m = loop.mark()
    loop.manip_goals_sent += 1
    tilted = QuaternionStamped()
    tilted.header.frame_id = 'gripper_base'
    tilted.quaternion.x, tilted.quaternion.w = 0.1, math.sqrt(1 - 0.01)
    loop.orientation.publish(tilted)
    loop.wait_message('orientation goal rotates about an axis other than z', m)
    m = loop.mark()
    loop.send_force(-1.0)
    loop.wait_message('force goal must be a finite force > 0 N', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(0.5, abs=1e-3) and f == pytest.approx(30.0, rel=2e-3)
    assert len(loop.trajectories) == n_traj        # nothing was sent to the driver


def test_new_goal_preempts_the_running_one(ros):
    loop = Loop(ros)
    _grasp_and_turn(loop, 0.0)
    m = loop.mark()
    loop.send_orientation(2.0)
    assert ros.spin_until(lambda: loop.manip.loop.state == 'executing', TIMEOUT)
    first = loop.trajectories[-1] if loop.trajectories else None
    # pre-empt half way
    assert ros.spin_until(lambda: loop.sim.positions[0] < loop.manip.loop.plan.angles[len(
        loop.manip.loop.plan.angles) // 3][0], TIMEOUT)
    loop.send_orientation(-0.5)
    loop.wait_state('reached', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(-0.5, abs=1e-3) and f == pytest.approx(30.0, rel=2e-3)
    assert first is not None and len(loop.trajectories) >= 2
    assert all(loop.value('state', s) != 'diverged' for s in loop.statuses[m:])


def test_driver_with_sign_minus_one_and_offset(ros):
    mapping = (('right_sign', -1), ('right_offset', 0.3), ('left_offset', -0.2),
               ('right_joint', 'r_joint'), ('left_joint', 'l_joint'))
    loop = Loop(ros, mapping, sim_params=(('initial_positions', [0.3, -0.2]),
                                          ('extra_joints', ['arm_joint_1', 'arm_joint_2'])))
    _grasp_and_turn(loop, 1.0)
    traj = loop.trajectories[-1]
    assert traj.joint_names == ['r_joint', 'l_joint']
    theta_r, theta_l = loop.manip.loop.plan.angles[-1]
    assert list(traj.points[-1].positions) == pytest.approx([0.3 - theta_r, -0.2 + theta_l],
                                                            abs=1e-12)


def test_driver_that_stops_following_is_diverged(ros):
    loop = Loop(ros)
    m = loop.mark()
    loop.send_force(20.0)
    assert ros.spin_until(lambda: loop.manip.loop.state == 'executing', TIMEOUT)
    loop.ros.executor.remove_node(loop.sim)      # the driver is stuck: no motion, no joint states
    loop.wait_state('diverged', m)
    assert loop.statuses[-1].level == b'\x02'
    assert ('no joint states' in loop.statuses[-1].message
            or 'did not follow' in loop.statuses[-1].message)
    loop.ros.executor.add_node(loop.sim)


def test_driver_that_publishes_but_does_not_move_is_diverged(ros):
    loop = Loop(ros)
    m = loop.mark()
    loop.sim.destroy_subscription(next(iter(loop.sim.subscriptions)))   # ignores trajectories
    loop.send_force(20.0)
    loop.wait_state('diverged', m)
    assert 'the joints stopped: they have not moved' in loop.statuses[-1].message


def test_gripper_sim_refuses_bad_trajectories_and_goes_on(ros):
    sim = ros.add(GripperSim(context=ros.context, parameter_overrides=[
        Parameter('publish_rate', value=1000.0)]))
    probe = ros.node('probe')
    pub = probe.create_publisher(JointTrajectory, 'joint_trajectory', 10)
    states = []
    probe.create_subscription(JointState, 'joint_states', states.append, 1000)
    ros.wait_matched(pub, timeout=TIMEOUT)

    def trajectory(names, *points):
        msg = JointTrajectory()
        msg.joint_names = list(names)
        for t, positions in points:
            p = JointTrajectoryPoint(positions=list(positions))
            p.time_from_start = Duration(sec=int(t), nanosec=int((t % 1) * 1e9))
            msg.points.append(p)
        return msg

    joints = ('right_finger_joint', 'left_finger_joint')
    for bad in (trajectory(('nope', 'left_finger_joint'), (0.1, (0.1, 0.1))),
                trajectory(joints, (0.1, (math.nan, 0.1))),
                trajectory(joints, (0.2, (0.1, 0.1)), (0.1, (0.2, 0.2))),
                trajectory(joints, (0.1, (0.1,))),
                trajectory(('right_finger_joint', 'right_finger_joint'), (0.1, (0.1, 0.1)))):
        pub.publish(bad)
    assert ros.spin_until(lambda: sim.refused == 5, TIMEOUT)
    pub.publish(trajectory(joints[:1], (0.05, (0.02,)), (0.1, (0.04,))))
    assert ros.spin_until(
        lambda: states and states[-1].position[0] == pytest.approx(0.04), TIMEOUT)
    assert states[-1].position[1] == 0.0 and list(states[-1].name) == list(joints)
    # and at 1 kHz it keeps publishing
    n = len(states)
    assert ros.spin_until(lambda: len(states) >= n + 50, TIMEOUT)


def test_shipped_yaml_configures_both_new_nodes(ros_factory):
    yaml = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
    ros = ros_factory(['--ros-args', '--params-file', str(yaml)])
    manip = ros.add(ManipulationNode(context=ros.context))
    sim = ros.add(GripperSim(context=ros.context))
    assert manip.get_parameter('max_step').value == pytest.approx(math.radians(0.5))
    assert manip.get_parameter('max_joint_velocity').value == 0.5
    assert manip.loop.gripper == paper_gripper() and manip.mapping == JointMapping()
    assert sim.get_parameter('publish_rate').value == 100.0
    assert sim.joints == ['right_finger_joint', 'left_finger_joint']


def test_bad_parameter_changes_are_rejected_with_a_reason(ros):
    manip = ros.add(ManipulationNode(context=ros.context))
    result = manip.set_parameters([Parameter('right_joint', value='left_finger_joint')])[0]
    assert not result.successful and 'right_joint and left_joint are both' in result.reason
    result = manip.set_parameters([Parameter('frame_id', value='')])[0]
    assert not result.successful and 'frame_id must not be empty' in result.reason
    result = manip.set_parameters([Parameter('max_joint_velocity', value=-1.0)])[0]
    assert not result.successful
    assert manip.set_parameters([Parameter('max_joint_velocity', value=1.5)])[0].successful
