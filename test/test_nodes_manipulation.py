# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The manipulation loop in-process: gripper_sim + solver_node + manipulation_node.

What is checked comes from solver_node's outputs (what the gripper really did), not the planner's
prediction: the achieved orientation and force, against the goals.
"""
import math
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, QuaternionStamped
import numpy as np
import pytest
from rclpy.action import ActionClient, get_action_names_and_types
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from softfinger_msgs.action import Manipulate
from softfinger_msgs.msg import GraspState
from softfinger_ros.core.frames import quaternion_about_z, yaw_from_quaternion
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.logic.message_conversion import stamp_to_ns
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
            Parameter('max_joint_velocity', value=1.0), Parameter('diagnostics_rate', value=20.0),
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
    loop.wait_state('succeeded', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(0.0, abs=1e-3) and f == pytest.approx(force, rel=2e-3)
    m = loop.mark()
    loop.send_orientation(degrees)
    loop.wait_state('succeeded', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(degrees, abs=1e-3)
    assert f == pytest.approx(force, rel=2e-3)


def test_grasp_then_orientation_goals_are_reached(ros):
    loop = Loop(ros)
    _grasp_and_turn(loop, 1.0)
    m = loop.mark()
    loop.send_orientation(-1.0)
    loop.wait_state('succeeded', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(-1.0, abs=1e-3) and f == pytest.approx(30.0, rel=2e-3)
    last = loop.statuses[-1]
    assert float(loop.value('predicted theta_obj [rad]', last)) == pytest.approx(
        math.radians(-1.0), abs=1e-9)
    low, high = (float(loop.value(f'reachable theta_obj {k} [rad]', last)) for k in ('min', 'max'))
    # +-2.349 deg at 30 N (docs/manipulation.md, docs/errors.md)
    assert (math.degrees(low), math.degrees(high)) == pytest.approx((-2.349, 2.349), abs=0.0005)


def test_loop_with_the_driver_at_1_khz(ros):
    # generous timeout: one single-threaded executor runs all nodes and the 1 kHz stream
    loop = Loop(ros, sim_params=(('joint_state_rate', 1000.0),), divergence_timeout=10.0)
    _grasp_and_turn(loop, -1.5)
    assert all(loop.value('state', s) != 'aborted' for s in loop.statuses)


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
    # a slow first trajectory (about 7 s), so the new goal reaches the driver while it runs
    assert loop.manip.set_parameters([Parameter('max_joint_velocity', value=0.1)])[0].successful
    arrivals = []       # for each trajectory the driver gets: was another one still running?
    (trajectory_sub,) = loop.sim.subscriptions
    execute = trajectory_sub.callback

    def arrive(msg):
        running = loop.sim.trajectory
        arrivals.append(running is not None
                        and loop.sim.get_clock().now().nanoseconds < running.end_ns)
        execute(msg)
    trajectory_sub.callback = arrive
    n, m = len(loop.trajectories), loop.mark()
    loop.send_orientation(2.0)
    assert ros.spin_until(lambda: arrivals, TIMEOUT)
    first_plan = loop.manip.loop.plan
    start = loop.sim.positions[0]
    assert ros.spin_until(lambda: abs(loop.sim.positions[0] - start) > 0.01, TIMEOUT)  # moving
    assert loop.manip.set_parameters([Parameter('max_joint_velocity', value=1.0)])[0].successful
    loop.send_orientation(-0.5)
    loop.wait_state('succeeded', m)
    theta, f = loop.settle()
    assert theta == pytest.approx(-0.5, abs=1e-3) and f == pytest.approx(30.0, rel=2e-3)
    # the driver got the +2 deg trajectory, then the -0.5 deg one while the first still ran
    assert arrivals == [False, True]
    assert len(loop.trajectories) == n + 2
    assert list(loop.trajectories[n].points[-1].positions) == pytest.approx(
        list(first_plan.angles[-1]), abs=1e-12)
    assert all(loop.value('state', s) != 'aborted' for s in loop.statuses[m:])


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
    loop.wait_state('aborted', m)
    assert loop.statuses[-1].level == b'\x02'
    assert loop.statuses[-1].message.startswith('aborted: diverged: ')
    assert ('no joint states' in loop.statuses[-1].message
            or 'the joints stopped' in loop.statuses[-1].message)
    loop.ros.executor.add_node(loop.sim)


def test_driver_that_publishes_but_does_not_move_is_diverged(ros):
    loop = Loop(ros)
    m = loop.mark()
    loop.sim.destroy_subscription(next(iter(loop.sim.subscriptions)))   # ignores trajectories
    loop.send_force(20.0)
    loop.wait_state('aborted', m)
    assert loop.statuses[-1].message.startswith('aborted: diverged: the joints stopped: they '
                                                'have not moved')


def test_gripper_sim_refuses_bad_trajectories_and_goes_on(ros):
    sim = ros.add(GripperSim(context=ros.context, parameter_overrides=[
        Parameter('joint_state_rate', value=1000.0)]))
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
    assert sim.get_parameter('joint_state_rate').value == 100.0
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


# -- the console scripts in processes of their own, driven over DDS -------------------------------
BIN = Path(sys.executable).parent
PAPER = paper_gripper()


class Script:
    """A console script in a process of its own, its stderr in a file (no pipe to fill)."""

    def __init__(self, tmp_path, name, *params, remaps=()):
        self.name = name
        self.log = tmp_path / f'{name}-{len(list(tmp_path.iterdir()))}.log'
        self.file = self.log.open('w')
        args = [str(BIN / name), '--ros-args',
                *(a for k, v in params for a in ('-p', f'{k}:={v}')),
                *(a for rule in remaps for a in ('-r', rule))]
        self.popen = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=self.file)

    def stop(self, sig=signal.SIGINT, timeout=60.0):
        """Stop it; return (exit status, its log)."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            self.popen.wait(timeout=timeout)
        finally:
            if self.popen.poll() is None:
                self.popen.kill()
                self.popen.wait()
            self.file.close()
        return self.popen.returncode, self.log.read_text()


@pytest.fixture
def scripts(tmp_path):
    """Start console scripts; at the end each must stop on SIGINT with 0 and no traceback."""
    started = []

    def start(name, *params, remaps=()):
        started.append(Script(tmp_path, name, *params, remaps=remaps))
        return started[-1]

    yield start
    for script in started:
        if script.popen.poll() is None or not script.file.closed:
            status, log = script.stop()
            if script.popen.returncode != -signal.SIGKILL:
                assert status == 0 and 'Traceback' not in log, f'{script.name}: {log[-3000:]}'


class Remote:
    """A probe in this process for manipulation_node and gripper_sim running elsewhere."""

    def __init__(self, ros, action='manipulate'):
        self.ros = ros
        self.node = ros.node('remote_probe')
        self.joint_states, self.statuses, self.trajectories = [], [], []
        self.trajectory_times = []      # (arrival, message)
        self.node.create_subscription(JointState, 'joint_states', self.joint_states.append, 1000)
        self.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                      self._on_trajectory, 100)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 1000)
        self.orientation = self.node.create_publisher(QuaternionStamped, 'orientation_goal', 10)
        self.force = self.node.create_publisher(Float64, 'grasp_force_goal', 10)
        self.action = ActionClient(self.node, Manipulate, action)
        self.solved = {}        # solver_node's grasp_state by stamp [ns]: (yaw [rad], force [N])
        self.node.create_subscription(GraspState, 'grasp_state', self._on_grasp_state, 1000)

    def _on_grasp_state(self, msg):
        o = msg.pose.orientation
        self.solved[stamp_to_ns(msg.header.stamp)] = (yaw_from_quaternion(o.x, o.y, o.z, o.w),
                                                      msg.normal_force_r)

    def solver_output(self, stamp):
        """
        Return solver_node's (yaw, force) for the joint state of ``stamp``, once it came.

        If that one output was lost on the way (best effort, a loaded machine), the output of a
        later joint state at the very same positions stands for it.
        """
        ns = stamp_to_ns(stamp)
        assert ns > 0, 'the result carries no stamp'

        def found():
            if ns in self.solved:
                return ns
            joints = {stamp_to_ns(m.header.stamp): tuple(m.position[:2])
                      for m in self.joint_states}
            return next((k for k in sorted(self.solved) if k > ns and k in joints
                         and ns in joints and joints[k] == joints[ns]), None)
        assert self.ros.spin_until(lambda: found() is not None, TIMEOUT), 'no solver output'
        return self.solved[found()]

    def assert_achieved(self, result):
        """Check that the result's state is solver_node's for the joint state of its stamp."""
        yaw, force = self.solver_output(result.stamp)
        assert result.yaw == pytest.approx(yaw, abs=1e-9)
        assert result.normal_force == pytest.approx(force, rel=1e-9)

    def _on_trajectory(self, msg):
        self.trajectories.append(msg)
        self.trajectory_times.append((time.monotonic(), msg))

    def _on_diag(self, msg):
        self.statuses += [(time.monotonic(), s) for s in msg.status if s.name == STATUS]

    def value(self, status, key):
        return next(kv.value for kv in status.values if kv.key == key)

    def wait_up(self):
        """Wait until manipulation_node hears the driver and the goals and action are matched."""
        assert self.ros.spin_until(lambda: self.statuses and self.joint_states and float(
            self.value(self.statuses[-1][1], 'joint state age [s]')) < 0.2, TIMEOUT)
        self.ros.wait_matched(self.orientation, self.force, timeout=TIMEOUT)
        assert self.action.wait_for_server(timeout_sec=TIMEOUT)

    def send(self, yaw=math.nan, force=math.nan, frame='', feedback=None):
        """Send an action goal; return its handle once accepted or rejected."""
        future = self.action.send_goal_async(
            Manipulate.Goal(yaw=yaw, normal_force=force, frame_id=frame),
            feedback_callback=(lambda m: feedback.append(m.feedback)) if feedback is not None
            else None)
        assert self.ros.spin_until(future.done, TIMEOUT)
        return future.result()

    def result(self, handle):
        future = handle.get_result_async()
        assert self.ros.spin_until(future.done, TIMEOUT)
        return future.result().status, future.result().result

    def orientation_goal(self, degrees, scale=1.0):
        msg = QuaternionStamped()
        msg.header.frame_id = 'gripper_base'
        q = msg.quaternion
        q.x, q.y, q.z, q.w = (scale * v for v in quaternion_about_z(math.radians(degrees)))
        self.orientation.publish(msg)

    def status_after(self, since, predicate):
        ok = self.ros.spin_until(lambda: any(t >= since and predicate(s)
                                             for t, s in self.statuses), TIMEOUT)
        assert ok, f'no such status; last: {self.statuses[-1][1].message}'
        return next(s for t, s in self.statuses if t >= since and predicate(s))

    def closing_force(self, stamp):
        """Return the normal force of the symmetric grasp at the joint state of ``stamp``."""
        ns = stamp_to_ns(stamp)
        assert self.ros.spin_until(lambda: any(stamp_to_ns(m.header.stamp) == ns
                                               for m in self.joint_states), TIMEOUT)
        positions = next(m for m in self.joint_states
                         if stamp_to_ns(m.header.stamp) == ns).position
        assert positions[0] == pytest.approx(positions[1], abs=1e-9)   # Newton's last digits
        # D = 2 L sin c, F = pi E D^2 / (2 cos c)^2 (docs/model.md, symmetric closing by c)
        tip = PAPER.fingertip
        return math.pi * tip.young_modulus * (PAPER.finger_length * math.tan(positions[0])) ** 2


def _joint_speeds(states):
    """Return the largest joint speed [rad/s] between consecutive joint states (by stamp)."""
    dt = np.diff([stamp_to_ns(s.header.stamp) for s in states]) * 1e-9   # whole ns first
    q = np.array([list(s.position[:2]) for s in states])
    keep = dt > 0
    return (np.abs(np.diff(q, axis=0)).max(axis=1)[keep] / dt[keep]).max()


def test_driver_joint_speed_under_repeated_pre_emption(ros, scripts):
    """Issue 19, item 2: gripper_sim's joints, not only the published points, within the limit."""
    scripts('gripper_sim', ('joint_state_rate', 200.0))
    scripts('manipulation_node', ('max_joint_velocity', 0.5), ('diagnostics_rate', 10.0),
            ('divergence_timeout', 1.0))
    remote = Remote(ros)
    remote.wait_up()
    status, result = remote.result(remote.send(force=30.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached, result.reason
    first = len(remote.joint_states)
    sent = time.monotonic()
    for k in range(12):      # +-1.5 deg, each sent 0.25 s of the driver into the one before
        n = len(remote.trajectories)
        remote.orientation_goal(1.5 if k % 2 == 0 else -1.5)
        assert ros.spin_until(lambda: len(remote.trajectories) > n, TIMEOUT)    # planned, sent
        m = len(remote.joint_states)            # 200 Hz: 50 joint states of the driver's time
        assert ros.spin_until(lambda: len(remote.joint_states) >= m + 50, TIMEOUT)
    remote.orientation_goal(0.5, scale=1e160)      # a valid quaternion, however scaled
    remote.status_after(sent, lambda s: remote.value(s, 'state') == 'succeeded'
                        and remote.value(s, 'goal number') == '14')
    states = remote.joint_states[first:]
    fastest = _joint_speeds(states)
    print(f'fastest joint of gripper_sim under 12 pre-emptions: {fastest:.4f} rad/s '
          f'({len(states)} joint states, {len(remote.trajectories)} trajectories)')
    assert fastest <= 0.5 * (1 + 1e-6)
    assert len(remote.trajectories) >= 10          # most goals pre-empted a running trajectory
    assert not any(remote.value(s, 'state') == 'aborted' for _, s in remote.statuses)
    assert math.degrees(float(remote.value(remote.statuses[-1][1], 'theta_obj [rad]'))) == \
        pytest.approx(0.5, abs=1e-6)


def test_the_action_from_a_client_in_another_process(ros, scripts):
    sim = scripts('gripper_sim')
    scripts('manipulation_node', ('diagnostics_rate', 10.0))
    remote = Remote(ros)
    remote.wait_up()
    feedback = []
    handle = remote.send(force=30.0, feedback=feedback)          # NaN yaw keeps theta_obj = 0
    assert handle.accepted
    status, result = remote.result(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached and result.reason == ''
    assert abs(result.normal_force - 30.0) <= 0.5        # goal_tolerance_force
    assert result.normal_force == pytest.approx(remote.closing_force(result.stamp), rel=1e-6)
    assert result.yaw == pytest.approx(0.0, abs=1e-9)
    assert feedback and all(0.0 <= f.progress <= 1.0 for f in feedback)
    feedback.clear()
    status, result = remote.result(remote.send(yaw=math.radians(1.0), feedback=feedback))
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert abs(result.yaw - math.radians(1.0)) <= math.radians(0.1)      # goal_tolerance_yaw
    assert abs(result.normal_force - 30.0) <= 0.5                        # NaN kept the force
    assert [f.progress for f in feedback] == sorted(f.progress for f in feedback)
    # refused by the planner: accepted, then aborted with the reason and the reachable range
    status, result = remote.result(remote.send(yaw=math.radians(10.0)))
    assert status == GoalStatus.STATUS_ABORTED and not result.reached
    assert result.reason.startswith('orientation goal +10.000 deg outside the reachable range [')
    assert abs(result.yaw - math.radians(1.0)) <= math.radians(0.1)     # nothing moved
    # rejected: the reason is on /diagnostics (the action protocol carries none)
    since = time.monotonic()
    assert not remote.send(yaw=0.0, frame='world').accepted
    remote.status_after(since, lambda s: "goal refused: orientation goal in frame 'world', "
                        "expected 'gripper_base'" in s.message)
    # not a frame name at all (issue 25, item 5): refused as such, at once
    for frame, text in (('/a b//', "goal refused: orientation goal frame_id '/a b//' is not a "
                                   'valid frame name'),
                        ('x' * 1_000_000, 'goal refused: orientation goal frame_id of 1000000 '
                                          'characters is not a valid frame name')):
        since = time.monotonic()
        assert not remote.send(yaw=0.0, frame=frame).accepted
        refused = remote.status_after(since, lambda s: text in s.message)
        assert len(refused.message) < 300
    # pre-empted by a newer goal
    feedback.clear()
    first = remote.send(yaw=math.radians(-2.0), feedback=feedback)
    assert ros.spin_until(lambda: feedback, TIMEOUT)
    second = remote.send(yaw=math.radians(0.5))
    status, result = remote.result(first)
    assert status == GoalStatus.STATUS_ABORTED and result.reason.startswith('pre-empted by goal')
    status, result = remote.result(second)
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert abs(result.yaw - math.radians(0.5)) <= math.radians(0.1)
    # canceled: the driver stops where it was commanded, between the start and the goal
    feedback.clear()
    handle = remote.send(yaw=math.radians(-2.0), feedback=feedback)
    assert ros.spin_until(lambda: any(f.progress > 0.2 for f in feedback), TIMEOUT)
    cancel = handle.cancel_goal_async()
    assert ros.spin_until(cancel.done, TIMEOUT) and len(cancel.result().goals_canceling) == 1
    status, result = remote.result(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.reason == 'canceled'
    assert math.radians(-2.0) < result.yaw < math.radians(0.5)
    canceled = time.monotonic()
    # on /diagnostics too (issue 25, item 3): canceled, not "goal reached", progress short of 1
    said = remote.status_after(canceled - 1.0, lambda s: remote.value(s, 'state') == 'canceled')
    assert said.level == b'\x00' and said.message.startswith('canceled')
    assert 0.2 <= float(remote.value(said, 'progress [1]')) < 1.0

    def still():            # the last 0.2 s of joint states at one position
        last = remote.joint_states[-20:]
        return len(last) == 20 and all(list(s.position) == list(last[0].position) for s in last)
    assert ros.spin_until(still, TIMEOUT)
    # stopped (within 0.1 s of motion) and held, timed by the driver's stamps (the test may hear
    # them late): the first joint state of the still position, after the result's own
    states = [m for m in remote.joint_states
              if stamp_to_ns(m.header.stamp) >= stamp_to_ns(result.stamp)]
    held = list(states[-1].position)
    first_still = len(states) - next((k for k, m in enumerate(reversed(states))
                                      if list(m.position) != held), len(states))
    stopped = (stamp_to_ns(states[first_still].header.stamp) - stamp_to_ns(result.stamp)) * 1e-9
    print(f"stopped {stopped:.3f} s after the canceled result's joint state")
    assert stopped < 1.0
    since = time.monotonic()
    settled = remote.status_after(since, lambda s: True)
    assert math.radians(-2.0) < float(remote.value(settled, 'theta_obj [rad]')) < \
        math.radians(0.5)
    # NaN and NaN: keep both, nothing to do
    status, result = remote.result(remote.send())
    assert status == GoalStatus.STATUS_SUCCEEDED
    # stale joint states: rejected (issue 18, item 4), the topic goals refused with the reason
    assert sim.stop()[0] == 0
    stopped = time.monotonic()
    remote.status_after(stopped, lambda s: float(remote.value(s, 'joint state age [s]')) > 0.6)
    since = time.monotonic()
    assert not remote.send(force=20.0).accepted
    status = remote.status_after(since, lambda s: 'goal refused: the latest joint state is ' in
                                 s.message)
    assert 's old (joint_state_timeout 0.5 s): is the driver running?' in status.message
    since = time.monotonic()
    remote.force.publish(Float64(data=20.0))
    remote.status_after(since, lambda s: remote.value(s, 'goal') == 'refused'
                        and 'the latest joint state is' in remote.value(s, 'reason'))


@pytest.mark.serial     # it measures the node against the clock: nothing else runs
def test_a_goal_flood_neither_starves_the_status_nor_hides_a_dead_driver(ros, scripts):
    """Issue 19, item 4: 1 kHz goals; the status on its period; a killed driver reported."""
    sim = scripts('gripper_sim')
    scripts('manipulation_node', ('diagnostics_rate', 10.0), ('divergence_timeout', 0.5))
    remote = Remote(ros)
    remote.wait_up()
    status, _ = remote.result(remote.send(force=30.0))
    assert status == GoalStatus.STATUS_SUCCEEDED
    before = int(remote.value(remote.status_after(time.monotonic(), lambda s: True),
                              'goals received'))
    start = time.monotonic()
    killed = None
    sent = 0
    while time.monotonic() < start + 4.0:
        remote.orientation_goal(1.0 if sent % 2 else -1.0)
        sent += 1
        if killed is None and time.monotonic() > start + 2.0:
            sim.popen.kill()                       # the driver dies in the middle of the flood
            killed = time.monotonic()
        ros.executor.spin_once(timeout_sec=0.0)
        deadline = start + sent * 1e-3
        while time.monotonic() < deadline:
            ros.executor.spin_once(timeout_sec=max(0.0, deadline - time.monotonic()))
    during = [t for t, _ in remote.statuses if start + 0.5 <= t <= killed]
    print(f'{sent} goals in {time.monotonic() - start:.2f} s; {len(during)} statuses in the '
          f'{killed - start - 0.5:.2f} s before the kill')
    # the node's own count: it took a flood (today about 4000 goals in the 4 s), not a trickle
    flooded = remote.status_after(killed, lambda s: int(remote.value(s, 'goals received'))
                                  - before >= 1000)
    taken = int(remote.value(flooded, 'goals received')) - before
    print(f'manipulation_node had taken {taken} goals by then')
    assert len(during) >= 0.8 * 10.0 * (killed - start - 0.5)       # at least its 10 Hz
    reported = remote.status_after(killed, lambda s: 'no joint states for' in s.message
                                   or 'the latest joint state is' in s.message)
    after = next(t for t, s in remote.statuses if s is reported) - killed
    print(f'the dead driver reported {after:.2f} s after the kill: {reported.message}')
    # the node's own account of the silence when it said so (0.51 s here): divergence_timeout
    # and a status period, not when the status reached this process (a loaded machine delays it)
    silence = float(re.search(r'(?:no joint states for|the latest joint state is) ([0-9.]+) s',
                              reported.message).group(1))
    assert silence < 0.5 + 0.5


def _driver_gap(remote, since_ns):
    """
    Return the longest interval [s] between the driver's joint states stamped after ``since_ns``.

    Counted once one stamped after now has come (the latest interval counts too).
    """
    now_ns = remote.node.get_clock().now().nanoseconds
    assert remote.ros.spin_until(lambda: any(stamp_to_ns(m.header.stamp) > now_ns
                                             for m in remote.joint_states[-100:]), TIMEOUT)
    stamps = sorted(stamp_to_ns(m.header.stamp) for m in remote.joint_states)
    stamps = [t for t in stamps if t > since_ns]
    return max(np.diff(stamps), default=0) * 1e-9


@pytest.mark.serial     # it measures the node against the clock: nothing else runs
def test_planning_time_is_never_silence_from_the_joints(ros, scripts):
    """
    Issue 19, item 5: a plan longer than divergence_timeout, a healthy driver: no divergence.

    Healthy is checked by the driver's own stamps: a goal during which a loaded machine held
    gripper_sim up for most of the timeout (the node rightly says so) is sent again, twice at most.
    """
    scripts('gripper_sim')
    # the finest steps at a light grasp (its reachable range is swept at the end of the plan:
    # 0.46 s here at 10 N, 0.37 s at 30 N, 0.17 s at 100 N, OpenBLAS in one thread): a plan
    # twice the timeout, still beyond it on a machine twice as fast
    scripts('manipulation_node', ('max_step', 1e-4), ('divergence_timeout', 0.2),
            ('diagnostics_rate', 10.0))
    remote = Remote(ros)
    remote.wait_up()
    for attempt in range(3):
        sent_ns = remote.node.get_clock().now().nanoseconds
        status, result = remote.result(remote.send(force=10.0 + attempt))
        gap = _driver_gap(remote, sent_ns)
        if status == GoalStatus.STATUS_SUCCEEDED or gap < 0.8 * 0.2:
            break
        print(f'attempt {attempt}: gripper_sim was silent for {gap:.3f} s: {result.reason}')
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached, (result.reason, gap)
    planning = float(remote.value(remote.statuses[-1][1], 'planning time [s]'))
    assert planning > 0.2
    if attempt == 0:        # no status of the goal ever said aborted
        assert not any(remote.value(s, 'state') == 'aborted' for _, s in remote.statuses)


def _goal_through_stops(ros, remote, force, process, stops, min_duration):
    """Send a force goal; stop ``process`` (SIGSTOP) ``stops`` times for 1.5 s while it runs."""
    handle = remote.send(force=force)
    count = len(remote.trajectories)
    assert ros.spin_until(lambda: len(remote.trajectories) > count, TIMEOUT)
    last = remote.trajectories[-1].points[-1].time_from_start
    assert last.sec + last.nanosec * 1e-9 > min_duration       # it runs through the stops
    stopped_ns = remote.node.get_clock().now().nanoseconds
    for _ in range(stops):
        ros.spin_until(lambda: False, 0.3)
        process.popen.send_signal(signal.SIGSTOP)
        time.sleep(1.5)
        process.popen.send_signal(signal.SIGCONT)
    status, result = remote.result(handle)
    gap = _driver_gap(remote, stopped_ns)
    print(f"{process.name} stopped: {result.reason or 'succeeded'}; the driver's longest gap "
          f'{gap:.3f} s')
    return status, result, gap


def test_a_held_up_node_never_calls_the_driver_silent(ros, scripts):
    """
    manipulation_node stopped twice for 1.5 s (SIGSTOP) while a trajectory runs: it succeeds.

    Its divergence_timeout is the default 1 s; the joint states that came meanwhile wait in its
    queue. Stopping the driver instead is divergence.
    """
    sim = scripts('gripper_sim')
    node = scripts('manipulation_node', ('diagnostics_rate', 10.0), ('max_joint_velocity', 0.01))
    remote = Remote(ros)
    remote.wait_up()
    status, result, _ = _goal_through_stops(ros, remote, 10.0, node, 2, 4.5)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.reason
    status, result, gap = _goal_through_stops(ros, remote, 30.0, sim, 1, 2.5)
    assert gap > 1.4
    assert status == GoalStatus.STATUS_ABORTED and 'no joint states for' in result.reason


def _speeds_since(remote, since_ns):
    """Return the fastest joint speed of the driver's joint states stamped after ``since_ns``."""
    return _joint_speeds([m for m in remote.joint_states
                          if stamp_to_ns(m.header.stamp) > since_ns])


def test_a_restarted_driver_is_commanded_from_where_it_is(ros, scripts):
    """Issue 25, items 1-2: grasp, restart gripper_sim (open), grasp again; its joints measured."""
    sim = scripts('gripper_sim')
    scripts('solver_node')
    scripts('manipulation_node', ('diagnostics_rate', 10.0))
    remote = Remote(ros)
    remote.wait_up()
    status, result = remote.result(remote.send(force=30.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached, result.reason
    remote.assert_achieved(result)
    assert abs(result.normal_force - 30.0) <= 0.5 and abs(result.yaw) <= math.radians(0.1)
    assert sim.stop()[0] == 0
    stopped_ns = ros.node('clock').get_clock().now().nanoseconds
    scripts('gripper_sim')                          # back open, at (0, 0)
    assert ros.spin_until(lambda: remote.joint_states and stamp_to_ns(
        remote.joint_states[-1].header.stamp) > stopped_ns, TIMEOUT)
    since = time.monotonic()
    remote.status_after(since, lambda s: float(remote.value(s, 'joint state age [s]')) < 0.2)
    n = len(remote.trajectories)
    status, result = remote.result(remote.send(force=30.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached, result.reason
    remote.assert_achieved(result)
    assert abs(result.normal_force - 30.0) <= 0.5
    first = remote.trajectories[n]
    print(f'after the restart: first point {list(first.points[0].positions)} at '
          f'{stamp_to_ns(first.points[0].time_from_start) * 1e-9:.3f} s')
    fastest = _speeds_since(remote, stopped_ns)
    print(f'fastest joint of the restarted gripper_sim: {fastest:.4f} rad/s')
    assert fastest <= 0.5 * (1 + 1e-6)


class ShortDriver(GripperSim):
    """A driver whose joints stop at ``reach`` [rad] (an obstacle, a joint limit)."""

    reach = 0.107

    def _advance(self, now_ns):
        super()._advance(now_ns)
        self.positions[:2] = [min(p, self.reach) for p in self.positions[:2]]


def test_a_goal_not_reached_is_aborted_with_the_numbers(ros, scripts):
    """Issue 25, item 2: joints within joint_tolerance of the end, the force 27 N: not reached."""
    ros.add(ShortDriver(context=ros.context))
    scripts('solver_node')
    scripts('manipulation_node', ('diagnostics_rate', 10.0), ('goal_time', 0.5))
    remote = Remote(ros)
    remote.wait_up()
    n = len(remote.trajectories)
    asked = time.monotonic()
    handle = remote.send(force=30.0)
    assert handle.accepted
    status, result = remote.result(handle)
    ended = time.monotonic()
    assert status == GoalStatus.STATUS_ABORTED and not result.reached
    remote.assert_achieved(result)
    assert result.normal_force < 29.5
    assert result.reason == (f'not reached: normal force {result.normal_force:.1f} N, goal '
                             '30.0 ± 0.5 N'), result.reason
    sent = next(t for t, m in remote.trajectory_times if m is remote.trajectories[n])
    aborted = remote.status_after(sent, lambda s: remote.value(s, 'state') == 'aborted')
    assert aborted.level == b'\x02' and aborted.message == f'aborted: {result.reason}'
    # not before goal_time after the trajectory's end (and its delivery allowance). The node
    # sent the trajectory no sooner than the plan's time after the goal was asked for, and the
    # result arrives no sooner than the abort: this span never understates the node's wait,
    # however late the test process hears the trajectory
    duration = stamp_to_ns(remote.trajectories[n].points[-1].time_from_start) * 1e-9
    planning = float(remote.value(aborted, 'planning time [s]'))
    assert ended - asked - planning >= duration + 0.1 + 0.5 - 0.02


@pytest.mark.serial     # it measures the node against the clock: nothing else runs
def test_sigint_ends_the_node_within_2_s_while_it_plans(ros, scripts):
    """Issue 25, item 5: the exit does not wait for a plan (nor for the planner's start-up)."""
    shm = Path('/dev/shm')

    def semaphores():
        return {p.name for p in shm.glob('sem.mp-*')} if shm.is_dir() else set()
    others = semaphores()
    scripts('gripper_sim')
    node = scripts('manipulation_node', ('max_step', 1e-4), ('diagnostics_rate', 10.0))
    remote = Remote(ros)
    remote.wait_up()
    before = semaphores() - others      # the planner pool's named semaphores, made by now
    since = time.monotonic()
    remote.force.publish(Float64(data=5.0))        # a plan of 1.5 s when quiet, longer loaded
    remote.status_after(since, lambda s: remote.value(s, 'goal') == 'planning')
    began = time.monotonic()
    status, log = node.stop(signal.SIGINT)
    took = time.monotonic() - began
    print(f'manipulation_node exited {took:.2f} s after SIGINT, while planning')
    assert status == 0 and 'Traceback' not in log, log[-2000:]
    assert took < 2.0
    # nothing is left behind: the pool's semaphores are unlinked (by the node's exit or, at the
    # latest, by multiprocessing's resource tracker, which may say so in the log: a race of the
    # tracker's pipe with the terminated planner, not a leak)
    deadline = time.monotonic() + 30.0
    while semaphores() & before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not semaphores() & before, (sorted(semaphores() & before), log[-2000:])


def test_the_action_is_renamed_by_the_remap_rules(ros, scripts):
    """Issue 28, item 3: -r manipulate:=my_gripper/manipulate moves the action, as for topics."""
    scripts('gripper_sim')
    scripts('manipulation_node', ('diagnostics_rate', 10.0),
            remaps=('manipulate:=my_gripper/manipulate',))
    remote = Remote(ros, action='my_gripper/manipulate')
    remote.wait_up()
    status, result = remote.result(remote.send(force=30.0))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.reached, result.reason
    assert '/my_gripper/manipulate' in [n for n, _ in get_action_names_and_types(remote.node)]
    # no server at the old name (clients of earlier tests in this process may still be listed)
    stray = ActionClient(remote.node, Manipulate, '/manipulate')
    assert not stray.wait_for_server(timeout_sec=2.0)


def test_force_without_contact_and_refusals_in_the_log(ros, scripts):
    """Issue 28, item 5: feedback says 0 N without contact as GraspState does; refusals logged."""
    scripts('gripper_sim', ('initial_positions', '[-0.5, -0.5]'))     # open, 1 s from contact
    scripts('solver_node', ('status_period', 0.2))
    node = scripts('manipulation_node', ('diagnostics_rate', 10.0))
    remote = Remote(ros)
    remote.wait_up()
    assert ros.spin_until(lambda: remote.solved, TIMEOUT)
    open_state = next(iter(remote.solved.values()))
    assert open_state[1] == 0.0                            # solver_node: 0 N without contact
    feedback = []
    status, result = remote.result(remote.send(force=30.0, feedback=feedback))
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert feedback and all(not math.isnan(f.normal_force) for f in feedback)
    assert feedback[0].normal_force == 0.0 and math.isnan(feedback[0].yaw)   # still open
    # a goal rejected at once and one the planner refuses: logged as refused, not as ended
    since = time.monotonic()
    assert not remote.send(yaw=0.0, frame='world').accepted
    status, result = remote.result(remote.send(yaw=math.radians(10.0)))
    assert status == GoalStatus.STATUS_ABORTED
    remote.status_after(since, lambda s: 'outside the reachable range' in s.message)
    code, log = node.stop()
    assert code == 0
    # (the second within a second of the first: counted in the next line of its kind)
    assert re.search(r"action goal \d+ refused: orientation goal in frame 'world'", log), log
    assert ' ended: orientation goal' not in log and 'Traceback' not in log
    assert 'leaked' not in log                    # the planner process ended cleanly
