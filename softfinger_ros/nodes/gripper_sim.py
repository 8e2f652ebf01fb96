# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
gripper_sim: a stand-in gripper driver that executes JointTrajectory and publishes joint_states.

    ros2 run softfinger_ros gripper_sim --ros-args --params-file config/softfinger.yaml

Subscribes ``joint_trajectory`` (trajectory_msgs/JointTrajectory, reliable) and executes it like a
ros2_control joint_trajectory_controller: linear interpolation of the positions between points at
their ``time_from_start``, counted from ``header.stamp`` (zero: on arrival); a new trajectory
replaces the running one from the current position; an empty one stops where the joints are.
Joints the trajectory does not name hold their position. Publishes ``joint_states``
(sensor_msgs/JointState, reliable, depth 10, like joint_state_broadcaster) at
``joint_state_rate`` with the driver's joint names (``right_joint``, ``left_joint``, then
``extra_joints`` at 0) in the driver's units: positions are what ``theta = sign * (position -
offset)`` maps to model angles, so solver_node and manipulation_node with the same mapping see it
as they would a real driver.

Bad trajectories (unknown or repeated joint names, a point whose positions do not match the names,
non-finite positions, times that do not increase) are refused with a logged reason; the running
trajectory goes on. The node never dies on input.
"""
from __future__ import annotations

import bisect
import math

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from softfinger_ros import contract
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.message_conversion import ns_to_stamp, stamp_to_ns
from softfinger_ros.logic.node_configs import GripperSimConfig
from softfinger_ros.logic.parameter_specs import Rebuild
from softfinger_ros.nodes.rclpy_qos import rclpy_qos
from softfinger_ros.nodes.runtime import restart_timer, run_node, startup_line
from trajectory_msgs.msg import JointTrajectory


TRAJECTORY_QOS = rclpy_qos(contract.TRAJECTORY_QOS)


class TrajectoryError(ValueError):
    """A JointTrajectory the simulator will not execute."""


class Trajectory:
    """Piecewise-linear positions of some joints: ``times`` [s] from the start, ``points``."""

    def __init__(self, start_ns: int, indices: list[int], start: list[float],
                 times: list[float], points: list[list[float]]):
        self.start_ns = start_ns
        self.indices = indices
        self.times = [0.0, *times]
        self.points = [start, *points]

    @property
    def end_ns(self) -> int:
        return self.start_ns + int(self.times[-1] * 1e9)

    def sample(self, now_ns: int) -> tuple[list[float], list[float]]:
        """Return (positions, velocities) of the trajectory's joints at ``now_ns``."""
        t = (now_ns - self.start_ns) / 1e9
        if t <= 0.0:
            return list(self.points[0]), [0.0] * len(self.indices)
        if t >= self.times[-1]:
            return list(self.points[-1]), [0.0] * len(self.indices)
        k = bisect.bisect_right(self.times, t)
        t0, t1 = self.times[k - 1], self.times[k]
        p0, p1 = self.points[k - 1], self.points[k]
        f = (t - t0) / (t1 - t0)
        return ([a + (b - a) * f for a, b in zip(p0, p1)],
                [(b - a) / (t1 - t0) for a, b in zip(p0, p1)])


def parse_trajectory(msg: JointTrajectory, joints: list[str], current: list[float],
                     now_ns: int) -> Trajectory:
    """
    Return the executable form of ``msg`` for the driver's ``joints``.

    TrajectoryError with a reason if ``msg`` cannot be executed.
    """
    names = list(msg.joint_names)
    unknown = [n for n in names if n not in joints]
    if unknown:
        raise TrajectoryError(f'unknown joint(s) {unknown} (this driver has {joints})')
    if len(set(names)) != len(names):
        raise TrajectoryError(f'repeated joint names in {names}')
    if not names:
        raise TrajectoryError('no joint names')
    indices = [joints.index(n) for n in names]
    times, points, previous = [], [], -math.inf
    for i, point in enumerate(msg.points):
        t = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        if len(point.positions) != len(names):
            raise TrajectoryError(f'point {i} has {len(point.positions)} positions for '
                                  f'{len(names)} joints')
        positions = [float(p) for p in point.positions]
        if not all(math.isfinite(p) for p in positions):
            raise TrajectoryError(f'point {i} has a non-finite position {positions}')
        if t < 0.0:
            raise TrajectoryError(f'time_from_start of point {i} is negative ({t:.9g} s)')
        if t <= previous:
            raise TrajectoryError(f'time_from_start of point {i} ({t:.9g} s) does not increase '
                                  f'(previous {previous:.9g} s)')
        times.append(t)
        points.append(positions)
        previous = t
    stamp = stamp_to_ns(msg.header.stamp)
    start = [current[j] for j in indices]
    if not points:                       # an empty trajectory stops the joints where they are
        return Trajectory(now_ns, indices, start, [], [])
    return Trajectory(stamp if stamp > 0 else now_ns, indices, start, times, points)


class GripperSim(Node):
    def __init__(self, node_name: str = contract.GRIPPER_SIM, **kwargs):
        super().__init__(node_name, **kwargs)
        parameter_specs.refuse_renamed(self, contract.GRIPPER_SIM)
        parameter_specs.declare(self, GripperSimConfig.SPECS)
        config = GripperSimConfig.from_values(
            parameter_specs.values(self, GripperSimConfig.SPECS))
        self.joints = list(config.joints)
        initial = list(config.initial_positions)
        self.positions = initial + [0.0] * (len(self.joints) - 2)
        self.velocities = [0.0] * len(self.joints)
        self.trajectory: Trajectory | None = None
        self.refused = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.pub = self.create_publisher(JointState, contract.JOINT_STATES, TRAJECTORY_QOS)
        trajectories = self.create_subscription(JointTrajectory, contract.JOINT_TRAJECTORY,
                                                self._on_trajectory, TRAJECTORY_QOS)
        self.get_logger().info(startup_line(
            f"joints {', '.join(self.joints)} from {initial} rad at "
            f"{config.values['joint_state_rate']:g} Hz", [trajectories], [self.pub]))
        self.config = config
        self._timer = self.create_timer(config.joint_state_period, self._tick)

    def _on_set_parameters(self, changes) -> SetParametersResult:
        """Apply a run-time change (only joint_state_rate is writable, its range checked)."""
        try:
            config = self.config.with_changes(changes)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=truncate(str(error)))
        old, self.config = self.config, config
        for line in parameter_specs.changes_text(old.values, config.values):
            self.get_logger().info(line)
        if Rebuild.TIMER in config.rebuilds(old):
            restart_timer(self._timer, round(config.joint_state_period * 1e9))
        return SetParametersResult(successful=True)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        now = self._now_ns()
        self._advance(now)
        try:
            self.trajectory = parse_trajectory(msg, self.joints, self.positions, now)
        except TrajectoryError as error:
            self.refused += 1
            self.get_logger().warning(truncate(f'trajectory refused: {error}'))
            return
        except Exception as error:        # never die on input
            self.refused += 1
            self.get_logger().error(f'trajectory refused: {error!r}')

    def _advance(self, now_ns: int) -> None:
        if self.trajectory is None:
            return
        positions, velocities = self.trajectory.sample(now_ns)
        for j, p, v in zip(self.trajectory.indices, positions, velocities):
            self.positions[j], self.velocities[j] = p, v
        if now_ns >= self.trajectory.end_ns:
            self.trajectory = None

    def _tick(self) -> None:
        now = self._now_ns()
        self._advance(now)
        msg = JointState()
        msg.header.stamp = ns_to_stamp(now)
        msg.name = list(self.joints)
        msg.position = list(self.positions)
        msg.velocity = list(self.velocities)
        self.pub.publish(msg)


def main(args=None) -> None:
    run_node(GripperSim, args)


if __name__ == '__main__':
    main()
