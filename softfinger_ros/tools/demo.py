# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The full pipeline on this machine: nodes, bag replay, recording, table and plots.

    python -m softfinger_ros.tools.demo [--bag BAG] [--out DIR] [--params-file YAML] [--rate R]

1. ``softfinger process`` of the bag offline (the reference, and the counts to wait for);
2. starts solver_node and stability_node, and records their outputs (the recorder of
   ``softfinger record``, in this process);
3. waits on the ROS graph -- both nodes present, the recorder subscribed to every output and
   matched with its publisher, both nodes subscribed to ``joint_states`` -- and plays the bag
   (default: the bundled swing sequence) into the nodes;
4. when every expected output has been recorded, stops everything with SIGINT;
5. prints the state at the end of every phase (or at ten instants for a bag that is not the
   swing sequence) from the live recording, checks it against the offline outputs, and writes
   the plots of the recording (``fig10.png``, ``timeseries.png``), the model's Fig. 5
   (``fig5_energy_vs_orientation.png``, for the fingertip of the parameters) and the grasp drawn
   from the offline bag's ``/grasp_markers`` (``swing.gif``, ``grasp.png``; none when the
   parameters set ``marker_rate`` to 0) into DIR;
6. the manipulation part (skip it with ``--no-manipulation``): starts gripper_sim, solver_node,
   stability_node and manipulation_node, waits on the graph until they are connected, grasps
   with 30 N, turns the object to +1, -1 and 0 deg,
   sends one unreachable goal, prints goal against the theta_obj and force solver_node reports,
   and the refusal, and writes ``manipulation.png``.

Exit status 0 when the live outputs equal the offline ones for every stamp and every reachable
manipulation goal was reached (within 1e-3 deg and 0.5 %) and the unreachable one refused; 1
otherwise or on an error (one line: a bag that cannot be processed, a node or stage that fails or
times out, each wait with its own deadline of ``--timeout`` seconds).
"""
from __future__ import annotations

import argparse
from collections import deque
import math
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from softfinger_ros import contract
from softfinger_ros.core.frames import yaw_from_quaternion
from softfinger_ros.core.swing import PHASE_NAMES, swing_sequence
from softfinger_ros.io import cdr
from softfinger_ros.io.bag_reader import BagError, BagReader
from softfinger_ros.io.msg_schemas import schema_dir
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.logic.parameter_specs import ModelConfig
from softfinger_ros.logic.status_reporting import LEVEL_NAMES
from softfinger_ros.nodes.bag_recorder import BagRecorder
from softfinger_ros.tools.animate import animate_bag
from softfinger_ros.tools.fingertip_figure import plot_fig5
from softfinger_ros.tools.plot import plot_outputs
from softfinger_ros.tools.process import (DISPLACEMENTS_TOPIC, ENERGY_TOPIC, INPUT_TOPIC,
                                          load_parameters, MARKER_TOPIC, POSE_TOPIC, process_bag,
                                          SOLVER_STATUS_TOPIC)


OUTPUTS = (POSE_TOPIC, DISPLACEMENTS_TOPIC, ENERGY_TOPIC)
RECORDED = OUTPUTS + (contract.DIAGNOSTICS, SOLVER_STATUS_TOPIC)
_DECODE = {POSE_TOPIC: cdr.decode_pose_stamped,
           DISPLACEMENTS_TOPIC: cdr.decode_joint_state,
           ENERGY_TOPIC: cdr.decode_float64}


def _share_file(*parts: str) -> Path:
    """Return a file of the package's share directory (next to msg_schemas/)."""
    return schema_dir().parent.joinpath(*parts)


class _Child:
    """A subprocess; the last lines of its stderr are kept for the error message if it fails."""

    def __init__(self, name: str, args: list[str]):
        self.name = name
        self.popen = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                      text=True)
        self.last: deque = deque(maxlen=5)
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.popen.stderr:
            self.last.append(line.rstrip('\n'))

    def check(self, what: str) -> None:
        """Raise RuntimeError if the child has exited (before ``what``)."""
        if self.popen.poll() is not None:
            raise RuntimeError(f'{self.name} exited ({self.popen.returncode}) before {what}; '
                               f'last output: {list(self.last)}')

    def stop(self, timeout: float = 15.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return self.popen.returncode


class _Graph:
    """The ROS graph as ``node`` sees it, spun (with a recorder that records): deadline waits."""

    def __init__(self, node, children: list[_Child], timeout: float,
                 recorder: BagRecorder | None = None):
        self.recorder, self.node = recorder, node
        self.children, self.timeout = children, timeout
        self.executor = SingleThreadedExecutor(context=self.node.context)
        self.executor.add_node(self.node)

    def wait(self, condition, what: str) -> None:
        """Spin until ``condition()``; RuntimeError after ``timeout`` or if a child exits."""
        end = time.monotonic() + self.timeout
        while not condition():
            for child in self.children:
                child.check(what)
            if time.monotonic() > end:
                raise RuntimeError(f'no {what} within {self.timeout:g} s')
            self.executor.spin_once(timeout_sec=0.05)
            if self.recorder is not None:
                self.recorder.discover()

    def nodes_present(self, *names: str) -> bool:
        present = {ns.rstrip('/') + '/' + name
                   for name, ns in self.node.get_node_names_and_namespaces()}
        return all(f'/{name}' in present for name in names)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()


def _by_stamp(path: Path) -> dict[str, dict[int, object]]:
    """
    Return, per topic of :data:`OUTPUTS`, its decoded messages by header stamp.

    Float64 messages are keyed by the stamps of the displacements they were published with, in
    order. One pass over the bag.
    """
    messages: dict[str, list] = {topic: [] for topic in OUTPUTS}
    with BagReader(path) as reader:
        for m in reader.messages(set(OUTPUTS)):
            messages[m.channel.topic].append(_DECODE[m.channel.topic](m.data))
    by_stamp = {topic: {stamp_to_ns(m.header.stamp): m for m in messages[topic]}
                for topic in OUTPUTS if topic != ENERGY_TOPIC}
    stamps = [stamp_to_ns(m.header.stamp) for m in messages[DISPLACEMENTS_TOPIC]]
    energies = messages[ENERGY_TOPIC]
    if len(stamps) != len(energies):
        raise RuntimeError(f'{path}: {len(energies)} energies but {len(stamps)} displacements')
    by_stamp[ENERGY_TOPIC] = dict(zip(stamps, energies))
    return by_stamp


def diagnostics_summary(path: Path) -> str:
    """
    Return a summary per /diagnostics status name.

    How often each level was published, and the last message.
    """
    levels: dict[str, dict[str, int]] = {}
    last: dict[str, str] = {}
    with BagReader(path) as reader:
        for m in reader.messages({contract.DIAGNOSTICS}):
            for status in cdr.decode_diagnostic_array(m.data).status:
                # cdr decodes the level as an int; LEVEL_NAMES has rclpy's 1-byte bytes keys
                level = LEVEL_NAMES.get(bytes([status.level]), str(status.level))
                counts = levels.setdefault(status.name, {})
                counts[level] = counts.get(level, 0) + 1
                last[status.name] = f'{level}: {status.message}'
    width = max((len(name) for name in levels), default=0)
    lines = ['/diagnostics (levels over the run; last message):']
    lines += [f'  {name:<{width}}  ' + ', '.join(f'{k} {v}' for k, v in counts.items())
              + f'  | {last[name]}' for name, counts in levels.items()]
    return '\n'.join(lines)


def _inputs(path: Path) -> list[tuple[int, dict[str, float]]]:
    with BagReader(path) as reader:
        out = []
        for m in reader.messages({INPUT_TOPIC}):
            js = cdr.decode_joint_state(m.data)
            out.append((stamp_to_ns(js.header.stamp), dict(zip(js.name, js.position))))
    return out


def _phases(stamps: list[int]):
    """Return (phase, swing) per sample if the stamps are the swing sequence's, else None."""
    if len(stamps) < 2 or stamps[1] <= stamps[0]:
        return None
    rel = (np.array(stamps) - stamps[0]) / 1e9
    for swings in range(1, 1000):
        end = swing_sequence(rate_hz=1.0, swings=swings).t[-1]   # its duration, cheaply
        if end > rel[-1] + 1e-6:
            return None
        if end >= rel[-1] - 1e-6:       # the only candidate: sample it at the bag's rate
            seq = swing_sequence(rate_hz=1e9 / (stamps[1] - stamps[0]), swings=swings)
            if len(seq) == len(stamps) and np.allclose(seq.t, rel, atol=1e-6):
                return seq.phase, seq.swing
            return None
    return None


def state_table(inputs, live: dict[str, dict[int, object]], right: str, left: str) -> str:
    """Return the live outputs at the end of every phase (swing sequence) or at ten instants."""
    stamps = [s for s, _ in inputs]
    phases = _phases(stamps)
    if phases is not None:
        phase, swing = phases
        rows = np.flatnonzero(np.r_[(np.diff(phase) != 0) | (np.diff(swing) != 0), True])
    else:
        rows = np.unique(np.linspace(0, len(stamps) - 1, 10).round().astype(int))
    header = (f"{'t [s]':>7} {'phase':<20} {'θ_r [deg]':>9} {'θ_l [deg]':>9} {'θ_obj [deg]':>11} "
              f"{'d_r [mm]':>8} {'d_l [mm]':>8} {'U [mJ]':>8}")
    lines = [header, '-' * len(header)]
    for i in rows:
        stamp, angles = inputs[i]
        label = ''
        if phases is not None:
            p = int(phases[0][i])
            label = f'{p} {PHASE_NAMES[p]}' + (f' #{phases[1][i] + 1}' if p >= 2 else '')
        pose = live[POSE_TOPIC].get(stamp)
        disp = live[DISPLACEMENTS_TOPIC].get(stamp)
        energy = live[ENERGY_TOPIC].get(stamp)
        theta = (f'{math.degrees(yaw_from_quaternion(*pose.pose.orientation)):11.3f}'
                 if pose else f"{'-':>11}")
        d = (f'{disp.position[0] * 1e3:8.3f} {disp.position[1] * 1e3:8.3f}' if disp
             else f"{'no output':>17}")
        u = f'{energy * 1e3:8.2f}' if energy is not None else f"{'-':>8}"
        lines.append(f'{(stamp - stamps[0]) / 1e9:7.2f} {label:<20} '
                     f'{math.degrees(angles.get(right, math.nan)):9.2f} '
                     f'{math.degrees(angles.get(left, math.nan)):9.2f} {theta} {d} {u}')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m softfinger_ros.tools.demo',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag', type=Path, default=_share_file('bags', 'swing_sequence.mcap'),
                        help='input bag with /joint_states (default: the bundled swing sequence)')
    parser.add_argument('--out', type=Path, default=Path('out') / 'pipeline',
                        help='directory for the bags and plots (default out/pipeline)')
    parser.add_argument('--params-file', type=Path,
                        default=_share_file('config', 'softfinger.yaml'),
                        help="the nodes' parameters (default: config/softfinger.yaml)")
    parser.add_argument('--rate', type=float, default=1.0, help='replay speed factor (default 1)')
    parser.add_argument('--timeout', type=float, default=300.0,
                        help='seconds to wait at most for each stage, e.g. the nodes to start '
                             '(default 300: a few seconds suffice on a quiet machine, more than '
                             '60 on a loaded one; the waits end as soon as the stage is done)')
    parser.add_argument('--no-manipulation', action='store_true',
                        help='skip the manipulation part (gripper_sim + manipulation_node)')
    args = parser.parse_args(argv)
    try:
        return _run(args)
    except (BagError, RuntimeError, ValueError, OSError) as exc:
        print(f'softfinger_ros.tools.demo: error: {exc}', file=sys.stderr)
        return 1


def _run(args) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    live_bag, offline_bag = args.out / 'live_outputs.mcap', args.out / 'offline_outputs.mcap'
    python = sys.executable

    summary = process_bag(args.bag, offline_bag, params_file=args.params_file)
    print(f'offline: {summary.input_messages} inputs -> '
          + ', '.join(f'{t} {summary.written[t]}' for t in OUTPUTS))

    ros_args = ['--ros-args', '--params-file', str(args.params_file)]
    children = [_Child(name, [python, '-m', f'softfinger_ros.nodes.{name}', *ros_args])
                for name in (contract.SOLVER_NODE, contract.STABILITY_NODE)]
    context = Context()
    rclpy.init(args=[], context=context)
    recorder = graph = None
    try:
        recorder = BagRecorder(live_bag, RECORDED, node_name='demo_recorder', context=context,
                               say=lambda text: None)
        graph = _Graph(recorder.node, children, args.timeout, recorder)
        graph.wait(lambda: graph.nodes_present(contract.SOLVER_NODE, contract.STABILITY_NODE),
                   'solver_node and stability_node in the ROS graph')
        graph.wait(lambda: recorder.matched() and all(
            recorder.node.count_publishers(t) >= 1 for t in RECORDED),
            'publisher of every recorded topic matched with the recorder')
        joint_states = '/' + contract.JOINT_STATES
        graph.wait(lambda: recorder.node.count_subscribers(joint_states) >= 2,
                   f'subscriptions of both nodes to {joint_states}')
        print(f'nodes up; playing {args.bag} at rate {args.rate:g}')
        player = _Child('play', [python, '-m', 'softfinger_ros.tools.cli', 'play', str(args.bag),
                                 '--rate', str(args.rate), '--min-subscribers', '2',
                                 '--wait-subscribers', str(args.timeout)])
        graph.wait(lambda: player.popen.poll() is not None, 'end of play')
        if player.popen.wait() != 0:
            raise RuntimeError(f'play failed: {list(player.last)}')
        for topic in OUTPUTS:
            graph.wait(lambda t=topic: recorder.count(t) >= summary.written[t],
                       f'{summary.written[topic]} messages on {topic}')
    finally:
        for child in reversed(children):
            child.stop()
        if graph is not None:
            graph.close()
        if recorder is not None:
            recorder.close()
        rclpy.try_shutdown(context=context)
    print(f'recorded {live_bag}')

    live, offline = _by_stamp(live_bag), _by_stamp(offline_bag)
    solver_values, _ = load_parameters(args.params_file)
    print(state_table(_inputs(args.bag), live, solver_values['right_joint'],
                      solver_values['left_joint']))
    print(diagnostics_summary(live_bag))
    same = all(live[t] == offline[t] for t in OUTPUTS)
    for topic in OUTPUTS:
        print(f'{topic}: live {len(live[topic])}, offline {len(offline[topic])}, '
              f"{'identical' if live[topic] == offline[topic] else 'DIFFERENT'}")
    gripper, _ = ModelConfig.from_values(solver_values)
    pictures = [*plot_outputs(live_bag, args.out),
                plot_fig5(gripper.fingertip, args.out / 'fig5_energy_vs_orientation.png')]
    if summary.written.get(MARKER_TOPIC):
        pictures += animate_bag(offline_bag, args.out)
    for path in pictures:
        print(f'wrote {path}')
    manipulated = True if args.no_manipulation else _manipulation(args)
    return 0 if same and manipulated else 1


def _wait_for_the_loop(children: list[_Child], timeout: float) -> None:
    """
    Wait on the ROS graph until the four nodes of the loop are there and connected.

    The nodes present, gripper_sim's ``joint_states`` subscribed by solver_node, stability_node
    and manipulation_node, ``joint_trajectory`` by gripper_sim, the goal topics by
    manipulation_node; RuntimeError after ``timeout`` or if a node exits.
    """
    context = Context()
    rclpy.init(args=[], context=context)
    node = rclpy.create_node('demo_graph', context=context)
    graph = _Graph(node, children, timeout)
    try:
        graph.wait(lambda: graph.nodes_present(contract.GRIPPER_SIM, contract.SOLVER_NODE,
                                               contract.STABILITY_NODE,
                                               contract.MANIPULATION_NODE),
                   'gripper_sim, solver_node, stability_node, manipulation_node in the graph')
        links = {contract.JOINT_STATES: (1, 3), contract.JOINT_TRAJECTORY: (1, 1),
                 contract.ORIENTATION_GOAL: (0, 1), contract.GRASP_FORCE_GOAL: (0, 1)}
        graph.wait(lambda: all(node.count_publishers('/' + topic) >= publishers
                               and node.count_subscribers('/' + topic) >= subscribers
                               for topic, (publishers, subscribers) in links.items()),
                   'publishers and subscribers of joint_states, joint_trajectory and the goals')
    finally:
        graph.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


MANIPULATION_FORCE = 30.0                 # [N]
MANIPULATION_GOALS = (1.0, -1.0, 0.0)     # [deg], then one out of reach
UNREACHABLE_GOAL = 5.0                    # [deg]


def _manipulation(args) -> bool:
    """Run step 6 of the module doc; return True if every goal ended as it should."""
    from softfinger_ros.tools.manipulation_demo import plot_manipulation, run_goals

    python = sys.executable
    ros_args = ['--ros-args', '--params-file', str(args.params_file)]
    names = ('gripper_sim', 'solver_node', 'stability_node', 'manipulation_node')
    children = [_Child(name, [python, '-m', f'softfinger_ros.nodes.{name}', *ros_args])
                for name in names]
    goals = [('force', MANIPULATION_FORCE)] + [('orientation', math.radians(g))
                                               for g in (*MANIPULATION_GOALS, UNREACHABLE_GOAL)]
    print(f"manipulation: {', '.join(names)}; grasp {MANIPULATION_FORCE:g} N, goals "
          + ', '.join(f'{g:+.1f}' for g in (*MANIPULATION_GOALS, UNREACHABLE_GOAL)) + ' deg')
    try:
        _wait_for_the_loop(children, args.timeout)
        recording = run_goals(goals, timeout=args.timeout)
    finally:
        for child in reversed(children):
            child.stop()
    header = (f"{'goal':>18} {'state':>9} {'θ_obj [deg]':>12} {'force [N]':>10}   "
              '(achieved: from solver_node)')
    lines, good = [header, '-' * len(header)], True
    for r in recording.results:
        goal = f'F {r.goal:g} N' if r.kind == 'force' else f'θ_obj {math.degrees(r.goal):+.3f}°'
        lines.append(f'{goal:>18} {r.state:>9} {math.degrees(r.theta_obj):12.4f} {r.force:10.4f}')
        if r.kind == 'orientation' and abs(math.degrees(r.goal)) >= UNREACHABLE_GOAL:
            good &= r.state == 'refused'
            lines.append(f"{'':>18} {r.message}")
        else:
            theta_goal = 0.0 if r.kind == 'force' else math.degrees(r.goal)
            as_expected = (r.state == 'reached'
                           and abs(math.degrees(r.theta_obj) - theta_goal) < 1e-3
                           and abs(r.force / MANIPULATION_FORCE - 1.0) < 5e-3)
            if not as_expected:         # say why, from manipulation_node's status
                lines.append(f"{'':>18} {r.message or 'no status said how it ended'}")
            good &= as_expected
    print('\n'.join(lines))
    print(f"wrote {plot_manipulation(recording, args.out / 'manipulation.png')}")
    if not good:
        print('manipulation: a goal did not end as expected', file=sys.stderr)
    return good


if __name__ == '__main__':
    raise SystemExit(main())
