# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The manipulation part of the main job: goals to manipulation_node, results from solver_node.

:func:`run_goals` sends grasp-force and orientation goals to a running manipulation_node one
after the other, waits for each to be reached (or refused) on /diagnostics, and reads what the
gripper achieved from solver_node's ``object_pose`` and ``fingertip_displacements`` -- not from
the planner. :func:`plot_manipulation` draws theta_obj and the force against time with the goals.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, QuaternionStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from softfinger_ros import contract
from softfinger_ros.core.frames import quaternion_about_z, yaw_from_quaternion
from softfinger_ros.logic.message_conversion import stamp_to_ns
from std_msgs.msg import Float64


STATUS_SUFFIX = ': manipulation'


@dataclass
class GoalResult:
    kind: str                   # "force" or "orientation"
    goal: float                 # [N] or [rad]
    state: str                  # reached (succeeded) / refused / aborted / timeout
    sent_at: float              # [s] since the start
    theta_obj: float = math.nan   # achieved, from solver_node [rad]
    force: float = math.nan       # achieved, from solver_node [N]
    message: str = ''


@dataclass
class Recording:
    t: list = field(default_factory=list)        # [s] since the start, per solver output
    theta_obj: list = field(default_factory=list)
    force: list = field(default_factory=list)
    results: list = field(default_factory=list)


class _Probe:
    def __init__(self, context: Context):
        self.node = rclpy.create_node('manipulation_demo', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.start = time.monotonic()
        self.orientation = self.node.create_publisher(
            QuaternionStamped, contract.ORIENTATION_GOAL, 10)
        self.force = self.node.create_publisher(Float64, contract.GRASP_FORCE_GOAL, 10)
        self.recording = Recording()
        self.theta = math.nan
        self.outputs = 0
        self.last_stamp_ns = 0
        self.statuses: list[tuple[float, object]] = []
        self.node.create_subscription(PoseStamped, contract.OBJECT_POSE, self._on_pose, 100)
        self.node.create_subscription(
            JointState, contract.FINGERTIP_DISPLACEMENTS, self._on_disp, 100)
        self.node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, self._on_diag, 100)

    def now(self) -> float:
        return time.monotonic() - self.start

    def _on_pose(self, msg) -> None:
        q = msg.pose.orientation
        self.theta = yaw_from_quaternion(q.x, q.y, q.z, q.w)

    def _on_disp(self, msg) -> None:
        contact = msg.position[0] != 0.0 or msg.position[1] != 0.0
        self.last_stamp_ns = stamp_to_ns(msg.header.stamp)
        rec = self.recording
        rec.t.append(self.now())
        rec.theta_obj.append(self.theta if contact else math.nan)
        rec.force.append(float(msg.effort[0]))
        self.outputs += 1

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name.endswith(STATUS_SUFFIX):
                self.statuses.append((self.now(), status))

    def spin_until(self, predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


def _value(status, key: str) -> str:
    return next((kv.value for kv in status.values if kv.key == key), '')


def _state(status) -> str:
    return _value(status, 'state')


def run_goals(goals, timeout: float = 30.0, settle: float = 0.3) -> Recording:
    """
    Send ``goals`` in turn; return the results and the time series of solver_node's outputs.

    Each goal is (kind, value): "force" [N] or "orientation" [rad]. RuntimeError if the nodes do
    not show up.
    """
    context = Context()
    rclpy.init(context=context)
    probe = _Probe(context)
    try:
        # manipulation_node itself says OK: it has fresh joint states and would plan a goal now
        # (solver outputs here do not mean that its own joint_states have arrived yet)
        ready = probe.spin_until(lambda: probe.outputs >= 3 and probe.statuses
                                 and probe.statuses[-1][1].level == DiagnosticStatus.OK
                                 and probe.orientation.get_subscription_count() > 0
                                 and probe.force.get_subscription_count() > 0, timeout)
        if not ready:
            latest = probe.statuses[-1][1].message if probe.statuses else 'none'
            raise RuntimeError(f'manipulation loop not up within {timeout:g} s (solver outputs '
                               f'{probe.outputs}, manipulation statuses {len(probe.statuses)}, '
                               f'the latest: {latest})')
        number = int(_value(probe.statuses[-1][1], 'goals received') or 0)
        for kind, value in goals:
            sent = probe.now()
            if kind == 'force':
                probe.force.publish(Float64(data=float(value)))
            else:
                msg = QuaternionStamped()
                msg.header.frame_id = contract.FRAME_ID
                msg.header.stamp = probe.node.get_clock().now().to_msg()
                q = msg.quaternion
                q.x, q.y, q.z, q.w = quaternion_about_z(value)
                probe.orientation.publish(msg)
            number += 1

            def final_status():       # the first status about this goal that says how it ended
                return next((s for _, s in probe.statuses
                             if (_value(s, 'goal number') == str(number)
                                 and _state(s) in ('succeeded', 'aborted'))
                             or (_value(s, 'goals received') == str(number)
                                 and _value(s, 'goal') == 'refused')), None)
            result = GoalResult(kind, value, 'timeout', sent)
            if probe.spin_until(lambda: final_status() is not None, timeout):
                status = final_status()
                result.state = ('refused' if _value(status, 'goal') == 'refused'
                                else {'succeeded': 'reached'}.get(_state(status), _state(status)))
                result.message = status.message
            # the outputs of a joint state sampled ``settle`` after the goal ended
            after = probe.node.get_clock().now().nanoseconds + int(settle * 1e9)
            if not probe.spin_until(lambda: probe.last_stamp_ns > after, timeout):
                raise RuntimeError(f'no solver output within {timeout:g} s after the {kind} goal')
            result.theta_obj, result.force = (probe.recording.theta_obj[-1],
                                              probe.recording.force[-1])
            probe.recording.results.append(result)
        return probe.recording
    finally:
        probe.close()
        rclpy.try_shutdown(context=context)


def plot_manipulation(recording: Recording, path: Path) -> Path:
    """
    Plot theta_obj [deg] and force [N] from solver_node against time.

    The goals are drawn as steps.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t0 = recording.t[0] if recording.t else 0.0
    t = [v - t0 for v in recording.t]
    fig, (ax_theta, ax_force) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
    ax_theta.plot(t, [math.degrees(v) for v in recording.theta_obj], label='θ_obj (solver_node)')
    ax_force.plot(t, recording.force, label='F (solver_node)')
    for r in recording.results:
        ax = ax_force if r.kind == 'force' else ax_theta
        value = r.goal if r.kind == 'force' else math.degrees(r.goal)
        sent = r.sent_at - t0
        ax.axvline(sent, color='tab:gray', linewidth=0.5)
        if r.state == 'reached':
            ax.hlines(value, sent, t[-1], colors='tab:red', linestyles='--',
                      linewidth=0.8)
            at = value
        else:          # an unreachable goal would squash the axis: mark it where the object is
            at = math.degrees(r.theta_obj) if r.kind == 'orientation' else r.force
        ax.annotate(f'goal {value:+.3g} ({r.state})', (sent, at), fontsize=7,
                    xytext=(2, 2), textcoords='offset points')
    ax_theta.set_ylabel('θ_obj [deg]')
    ax_force.set_ylabel('normal force [N]')
    ax_force.set_xlabel('time since the first solver output [s]')
    for ax in (ax_theta, ax_force):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='lower right', fontsize=8)
    ax_theta.set_title('Quasi-static manipulation: gripper_sim + solver_node + manipulation_node')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
