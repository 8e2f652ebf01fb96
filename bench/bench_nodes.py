# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
solver_node under load against relays measured in the same runs: loss, latency, CPU per message.

    python bench/bench_nodes.py                        # every section below, about 8 minutes
    python bench/bench_nodes.py --sections cpu --repeat 3 --json out.json

Every run is a set of processes on a private ROS_DOMAIN_ID (localhost only), all nodes on the same
executor (``--executor``, default events) with solver_node's QoS (best-effort input of depth 1000,
reliable outputs of depth 10):

- feeder: publishes /joint_states (reliable, depth 10, like joint_state_broadcaster) at ``rate``,
  header.stamp = wall clock at publish; the angles swing (8 deg +- 20 deg at 0.25 Hz, always a
  valid grasp, so every input yields an object_pose). It publishes pre-built CDR bytes so that
  the feeder's own cost does not decide the result;
- members, each in its own namespace and process, all fed by the same messages:
  ``solver`` (solver_node), ``relay`` (JointState in -> PoseStamped out, rclpy messages: the
  latency baseline), ``relay3`` (the naive message relay that publishes three outputs --
  PoseStamped, JointState, Float64 -- without solving), ``rawrelay`` (raw JointState bytes in ->
  PoseStamped bytes out: the lightest relay rclpy allows), ``rawrelay3`` (the same with those
  three outputs), ``relay6`` (the naive message relay that publishes, as rclpy message objects,
  everything solver_node publishes for a valid grasp -- object_pose, fingertip_displacements,
  potential_energy, predicted_effort, grasp_state and the /tf TFMessage -- without solving: the
  CPU baseline of the issue), ``rawrelay6`` (the same outputs as CDR bytes from raw bytes: the
  lightest relay with them), ``solver_base`` (solver_node of the ``--base`` worktree) and
  ``stability`` (stability_node on solver's grasp_state, counting the messages it takes);
- receiver: raw subscriptions to every member's object_pose (reliable, depth 1000), latency =
  wall clock at reception - header.stamp;
- with ``load``: one busy process per core at normal priority for the whole run.

CPU per input message = user + sys time of a member's process (all threads, /proc/PID/stat) from
the feeder's first message until the receiver has every output, over the messages fed.

Sections: ``sweep`` (rates up to the loss limit: the highest loss-free rate of solver, relay and
rawrelay), ``stability`` (stability_node taking solver's grasp_state at solver's highest loss-free
rate: does it keep up?), ``3k`` (3 kHz latency, solver vs relay and rawrelay), ``loaded`` (the same
at 1 kHz with both cores busy), ``cpu`` (1 kHz, CPU per message of solver, rawrelay6 and rawrelay3
in the same runs).
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time


ROOT = Path(__file__).resolve().parents[1]
POSE_TOPICS = {'solver': '/solver/object_pose',
               'solver_nomarkers': '/solver_nomarkers/object_pose',
               'rawrelay6': '/rawrelay6/object_pose', 'relay6': '/relay6/object_pose',
               'solver_base': '/solver_base/object_pose',
               'traced': '/traced/object_pose', 'traced_base': '/traced_base/object_pose',
               'relay': '/relay/object_pose', 'relay3': '/relay3/object_pose',
               'rawrelay': '/rawrelay/object_pose', 'rawrelay3': '/rawrelay3/object_pose',
               'rawsolve3': '/rawsolve3/object_pose'}
CLOCK_TICK = os.sysconf('SC_CLK_TCK')
WITH_REPORT = ('stability', 'traced', 'traced_base')     # print JSON at SIGINT
# the members named *_base run the package of this tree (--base): main before a change
BASE_TREE = os.environ.get('SOFTFINGER_BENCH_BASE', '')
FINGERTIPS = ('right_fingertip', 'left_fingertip')


# ---------------------------------------------------------------------------------------------
# roles (each runs in its own process)
# ---------------------------------------------------------------------------------------------
def relay_node(kind: str):
    """
    Return a relay node of ``kind`` with the same QoS as solver_node (rclpy must be initialised).

    ``relay``: JointState -> PoseStamped; ``relay3``: -> PoseStamped, JointState, Float64;
    ``rawrelay``: CDR bytes -> PoseStamped CDR bytes; ``rawrelay3``: CDR bytes -> the three
    outputs' CDR bytes; ``rawrelay6``: CDR bytes -> the CDR bytes of solver_node's six outputs of
    a valid grasp (the five topics and /tf); ``rawsolve3``: rawrelay3 that publishes the bare
    solve of the angles
    (``QuasiStaticSolver.solve`` on position[0], position[1]: no checks, counters, status or
    markers).
    """
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from softfinger_ros import contract
    from softfinger_ros.core.gripper import QuasiStaticSolver
    from softfinger_ros.core.paper_parameters import paper_gripper
    from softfinger_msgs.msg import GraspState
    from softfinger_ros.io import cdr
    from softfinger_ros.logic import hot_path
    from softfinger_ros.nodes.rclpy_qos import rclpy_qos
    from softfinger_ros.nodes.solver_node import EFFORT_QOS, OUTPUT_QOS, TF_QOS
    from std_msgs.msg import Float64
    from tf2_msgs.msg import TFMessage

    class Relay(Node):
        def __init__(self):
            super().__init__(kind, namespace=f'/{kind}')
            self.pose_pub = self.create_publisher(PoseStamped, 'object_pose', OUTPUT_QOS)
            if kind in ('relay3', 'rawrelay3', 'rawsolve3', 'rawrelay6', 'relay6'):
                self.disp_pub = self.create_publisher(JointState, 'fingertip_displacements',
                                                      OUTPUT_QOS)
                self.energy_pub = self.create_publisher(Float64, 'potential_energy', OUTPUT_QOS)
            if kind in ('rawrelay6', 'relay6'):
                self.effort_pub = self.create_publisher(JointState, 'predicted_effort',
                                                        EFFORT_QOS)
                self.grasp_pub = self.create_publisher(GraspState, 'grasp_state',
                                                       rclpy_qos(contract.GRASP_STATE_QOS))
                self.tf_pub = self.create_publisher(TFMessage, '/tf', TF_QOS)
            callback = {'relay': self.on_msg, 'relay3': self.on_msg3, 'rawrelay': self.on_raw,
                        'rawrelay3': self.on_raw3, 'rawsolve3': self.on_rawsolve3,
                        'rawrelay6': self.on_raw6, 'relay6': self.on_msg6}[kind]
            self.solve = QuasiStaticSolver(paper_gripper()).solve
            self.create_subscription(JointState, '/joint_states', callback,
                                     rclpy_qos(contract.JOINT_STATES_IN),
                                     raw=kind.startswith('raw'))

        def _pose(self, msg):
            out = PoseStamped()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = 'gripper_base'
            out.pose.position.x = msg.position[0]
            out.pose.orientation.w = 1.0
            return out

        def on_msg(self, msg):
            self.pose_pub.publish(self._pose(msg))

        def on_msg3(self, msg):
            self.pose_pub.publish(self._pose(msg))
            disp = JointState()
            disp.header.stamp = msg.header.stamp
            disp.header.frame_id = 'gripper_base'
            disp.name = list(FINGERTIPS)
            disp.position = [msg.position[0], msg.position[1]]
            disp.effort = [msg.position[0], msg.position[1]]
            self.disp_pub.publish(disp)
            self.energy_pub.publish(Float64(data=msg.position[0]))

        def on_msg6(self, msg):
            from geometry_msgs.msg import TransformStamped
            self.on_msg3(msg)
            effort = JointState()
            effort.header.stamp = msg.header.stamp
            effort.header.frame_id = 'gripper_base'
            effort.name = list(msg.name)
            effort.effort = [msg.position[0], msg.position[1]]
            self.effort_pub.publish(effort)
            grasp = GraspState()
            grasp.header.stamp = msg.header.stamp
            grasp.header.frame_id = 'gripper_base'
            grasp.pose.position.x = grasp.d_r = grasp.d_l = msg.position[0]
            grasp.status = 1
            self.grasp_pub.publish(grasp)
            t = TransformStamped()
            t.header.stamp = msg.header.stamp
            t.header.frame_id = 'gripper_base'
            t.child_frame_id = 'object'
            t.transform.translation.x = msg.position[0]
            t.transform.rotation.w = 1.0
            self.tf_pub.publish(TFMessage(transforms=[t]))

        def on_raw(self, data):
            msg = cdr.decode_joint_state(data)
            stamp = msg.header.stamp
            self.pose_pub.publish(cdr.pose_stamped_bytes(stamp.sec, stamp.nanosec, 'gripper_base',
                                                         msg.position[0], 0.0, 0.0,
                                                         0.0, 0.0, 0.0, 1.0))

        def on_raw3(self, data):
            msg = cdr.decode_joint_state(data)
            sec, nanosec = msg.header.stamp
            p = msg.position
            self.pose_pub.publish(cdr.pose_stamped_bytes(sec, nanosec, 'gripper_base', p[0], 0.0,
                                                         0.0, 0.0, 0.0, 0.0, 1.0))
            self.disp_pub.publish(cdr.joint_state_bytes(sec, nanosec, 'gripper_base', FINGERTIPS,
                                                        (p[0], p[1]), (), (p[0], p[1])))
            self.energy_pub.publish(cdr.encode_float64(p[0]))

        def on_raw6(self, data):
            msg = cdr.decode_joint_state(data)
            sec, nanosec = msg.header.stamp
            a, b = msg.position
            frame = 'gripper_base'
            self.pose_pub.publish(cdr.pose_stamped_bytes(sec, nanosec, frame, a, b, 0.0, 0.0,
                                                         0.0, 0.0, 1.0))
            self.disp_pub.publish(cdr.joint_state_bytes(sec, nanosec, frame, FINGERTIPS,
                                                        (a, b), (), (a, b)))
            self.energy_pub.publish(cdr.encode_float64(a))
            self.effort_pub.publish(cdr.joint_state_bytes(sec, nanosec, frame, msg.name, (),
                                                          (), (a, b)))
            self.grasp_pub.publish(cdr.grasp_state_bytes(sec, nanosec, frame, (a,) * 18, 1))
            self.tf_pub.publish(hot_path.transform(frame, 'object', sec, nanosec, a, b, 0.0))

        def on_rawsolve3(self, data):
            msg = cdr.decode_joint_state(data)
            sec, nanosec = msg.header.stamp
            p = msg.position
            s = self.solve(p[0], p[1])
            self.pose_pub.publish(cdr.pose_stamped_bytes(sec, nanosec, 'gripper_base', s.x, s.y,
                                                         0.0, 0.0, 0.0, s.theta_obj, 1.0))
            self.disp_pub.publish(cdr.joint_state_bytes(sec, nanosec, 'gripper_base', FINGERTIPS,
                                                        (s.d_r, s.d_l), (),
                                                        (s.force_r, s.force_l)))
            self.energy_pub.publish(cdr.encode_float64(s.energy))

    return Relay()


def run_relay(kind: str, executor_name: str) -> None:
    import rclpy
    from softfinger_ros.nodes.runtime import spin

    rclpy.init()
    spin(relay_node(kind), executor_name)


def run_stability(executor_name: str) -> None:
    """
    Run stability_node on /solver's outputs.

    At exit it prints the grasp_state messages it took (``joined``: every solved input's) and the
    messages it received per topic.
    """
    import rclpy
    from softfinger_ros.nodes.runtime import spin
    from softfinger_ros.nodes.stability_node import StabilityNode

    rclpy.init(args=['x', '--ros-args', '--log-level', 'error',
                     '-r', 'joint_states:=/joint_states'])
    node = StabilityNode(namespace='/solver')
    counts = {'joined': 0, 'grasp_state': 0}
    take = node._on_grasp_state
    [sub] = [s for s in node.subscriptions if s.topic_name == '/solver/grasp_state']

    def counted(msg):
        take(msg)
        counts['grasp_state'] += 1
        counts['joined'] += 1
    sub.callback = counted
    spin(node, executor_name)
    print(json.dumps(counts), flush=True)


def run_traced(namespace: str, executor_name: str) -> None:
    """
    Run solver_node with every callback timed, to find where inputs are lost.

    At exit (SIGINT) it prints JSON: the inputs its subscription delivered, gaps > 100 ms between
    two of them, the longest callbacks (input, marker and status timers) and the garbage
    collector's pauses.
    """
    import gc

    import rclpy
    from softfinger_ros.logic.solver_pipeline import INPUTS_RECEIVED
    from softfinger_ros.nodes.runtime import spin
    from softfinger_ros.nodes.solver_node import SolverNode

    rclpy.init(args=['x', '--ros-args', '--log-level', 'error',
                     '-r', 'joint_states:=/joint_states'])
    node = SolverNode(namespace=f'/{namespace}')
    import struct

    clock = time.monotonic
    inputs, slow, gcs, behind = [], [], [], []
    stamp_of = struct.Struct('<iI').unpack_from

    def timed(name, callback, record_input):
        def call(*args):
            t0 = clock()
            if record_input:        # how far behind the feeder: wall clock - header.stamp
                sec, nanosec = stamp_of(args[0], 4)
                behind.append(time.time_ns() - sec * 1_000_000_000 - nanosec)
            callback(*args)
            dt = clock() - t0
            if record_input:
                inputs.append(t0)
            if dt > 0.005:
                slow.append((name, len(inputs), round(dt * 1e3, 1)))
        return call
    node.joint_sub.callback = timed('input', node.joint_sub.callback, True)
    for timer in node.timers:
        timer.callback = timed(getattr(timer.callback, '__name__', 'timer'), timer.callback, False)
    gc_start = {}

    def on_gc(phase, info):
        if phase == 'start':
            gc_start[0] = clock()
        elif 0 in gc_start:
            gcs.append((info['generation'], clock() - gc_start.pop(0)))
    gc.callbacks.append(on_gc)
    counters = node.pipeline.counters
    spin(node, executor_name)
    gaps = [(i, round((b - inputs[0]) * 1e3), round((b - a) * 1e3))
            for i, (a, b) in enumerate(zip(inputs, inputs[1:]), 1) if b - a > 0.1]
    marks = sorted({0, 1, 10, 100, 300, 1000, 2000, 4000, len(behind) - 1} & set(
        range(len(behind))))
    print(json.dumps({'delivered': len(inputs), 'counted': counters[INPUTS_RECEIVED],
                      'behind_ms_at_input': {i: round(behind[i] / 1e6, 1) for i in marks},
                      'gaps_over_100ms': gaps,
                      'slow_callbacks': sorted(slow, key=lambda x: -x[2])[:8],
                      'gc': {g: [sum(1 for gen, _ in gcs if gen == g),
                                 round(max([d for gen, d in gcs if gen == g] or [0]) * 1e3, 2)]
                             for g in (0, 1, 2)}}), flush=True)


def run_feeder(rate: float, duration: float, subscribers: int) -> None:
    import rclpy
    from sensor_msgs.msg import JointState
    from softfinger_ros.io import cdr

    rclpy.init()
    node = rclpy.create_node('feeder')
    pub = node.create_publisher(JointState, '/joint_states', 10)
    deadline = time.monotonic() + 60.0
    while pub.get_subscription_count() < subscribers:
        if time.monotonic() > deadline:
            raise SystemExit('feeder: subscribers never matched')
        time.sleep(0.01)
    time.sleep(1.0)           # let the other side of every match settle as well
    n = int(round(rate * duration))
    period = 1.0 / rate
    names = ('right_finger_joint', 'left_finger_joint')
    close, amp, w = math.radians(8.0), math.radians(20.0), 2 * math.pi * 0.25
    print('start', flush=True)
    start = time.perf_counter()
    late = 0
    for i in range(n):
        target = start + i * period
        while True:
            now = time.perf_counter()
            if now >= target:
                break
            if target - now > 0.0003:
                time.sleep(target - now - 0.0002)
        if now - target > period:
            late += 1
        a = amp * math.sin(w * i * period)
        sec, nanosec = divmod(time.time_ns(), 1_000_000_000)
        pub.publish(cdr.joint_state_bytes(sec, nanosec, '', names, (close + a, close - a)))
    elapsed = time.perf_counter() - start
    pub.wait_for_all_acked()
    print(json.dumps({'sent': n, 'elapsed': elapsed, 'achieved_rate': n / elapsed,
                      'late': late}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def run_receiver(members: list[str], expected: int, timeout: float) -> None:
    import struct

    from geometry_msgs.msg import PoseStamped
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node('receiver')
    lat = {m: [] for m in members}
    stamps = {m: set() for m in members}
    unpack_stamp = struct.Struct('<iI').unpack_from

    def make(member):
        lat_m, stamps_m = lat[member], stamps[member]

        def cb(data):
            now = time.time_ns()
            sec, nanosec = unpack_stamp(data, 4)
            s = sec * 1_000_000_000 + nanosec
            lat_m.append(now - s)
            stamps_m.add(s)
        return cb

    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    subs = [node.create_subscription(PoseStamped, POSE_TOPICS[m], make(m), qos, raw=True)
            for m in members]
    executor = EventsExecutor()      # the lightest way to take several kHz in Python
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while any(sub.get_publisher_count() < 1 for sub in subs):   # every producer discovered
        if time.monotonic() > deadline:
            raise SystemExit('receiver: publishers never matched')
        executor.spin_once(timeout_sec=0.05)
    settle = time.monotonic() + 1.0          # and the publishers' side of the match
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.05)
    print('ready', flush=True)
    end = time.monotonic() + 120.0 + timeout
    first = None
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if first is None and any(lat.values()):
            first = time.monotonic()
            end = first + timeout
        if all(len(v) >= expected for v in stamps.values()):
            break
    print(json.dumps({m: {'received': len(v), 'unique': len(stamps[m]), 'latency_ns': v}
                      for m, v in lat.items()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def run_busy() -> None:
    while True:
        pass


def _swing_messages(count: int, first: int) -> list[bytes]:
    """
    Return ``count`` of the feeder's CDR JointStates (its swing at 1 kHz) from message ``first``.

    Their stamps are 1 ms apart.
    """
    from softfinger_ros.io import cdr

    names = ('right_finger_joint', 'left_finger_joint')
    close, amp, w = math.radians(8.0), math.radians(20.0), 2 * math.pi * 0.25
    out = []
    for i in range(first, first + count):
        a = amp * math.sin(w * i * 1e-3)
        sec, nanosec = divmod(1_700_000_000 * 10**9 + i * 10**6, 10**9)
        out.append(cdr.joint_state_bytes(sec, nanosec, '', names, (close + a, close - a)))
    return out


def run_callback(messages: int, passes: int) -> None:
    """
    Run section ``callback``: time solver_node's serialized callback against rawrelay3's.

    In one process: the per-message work of solver_node's serialized callback
    (``SolverNode._on_serialized_joint_state``, its real publishers, no subscriber) and of
    rawrelay3's (``on_raw3``) on the same messages, passes interleaved; ``warm``: back to back,
    ``cold``: the caches evicted (8 MiB written) before every call, as between the messages of a
    1 kHz stream on a busy machine. Then solver_node's parts, each in a warm loop. Prints JSON
    (medians over passes, us per message).
    """
    import statistics

    import rclpy
    from softfinger_ros.io import cdr
    from softfinger_ros.logic.solver_pipeline import SolverPipeline
    from softfinger_ros.nodes.solver_node import SolverNode

    rclpy.init(args=['x', '--ros-args', '--log-level', 'error'])
    solver = SolverNode(namespace='/callback_solver')
    relay = relay_node('rawrelay3')
    callbacks = {'solver': solver._on_serialized_joint_state, 'rawrelay3': relay.on_raw3}
    clock = time.perf_counter_ns
    evict = bytearray(8 << 20)
    line = bytes(len(evict[::64]))
    times = {(m, mode): [] for m in callbacks for mode in ('warm', 'cold')}
    first = 0
    for k in range(passes):
        order = list(callbacks) if k % 2 == 0 else list(callbacks)[::-1]
        for mode in ('warm', 'cold'):
            for member in order:
                data, callback = _swing_messages(messages, first), callbacks[member]
                first += messages
                if mode == 'warm':
                    t0 = clock()
                    for d in data:
                        callback(d)
                    total = clock() - t0
                else:
                    total = 0
                    for d in data:
                        evict[::64] = line
                        t0 = clock()
                        callback(d)
                        total += clock() - t0
                times[member, mode].append(total / messages / 1e3)
    out = {f'{m}_{mode}': statistics.median(v) for (m, mode), v in times.items()}
    for mode in ('warm', 'cold'):
        out[f'ratio_{mode}'] = out[f'solver_{mode}'] / out[f'rawrelay3_{mode}']
        out[f'extra_{mode}'] = out[f'solver_{mode}'] - out[f'rawrelay3_{mode}']

    # solver_node's parts, warm, on a pipeline of its own
    pipeline = SolverPipeline(solver.pipeline.gripper, solver.pipeline.mapping,
                              solver.pipeline.frame_id)
    parts = {name: [] for name in ('decode', 'angles', 'solve', 'handle', 'publish')}
    publishers = (solver.pose_pub, solver.disp_pub, solver.energy_pub, solver.effort_pub,
                  solver.grasp_pub)
    for _ in range(passes):
        data = _swing_messages(messages, first)
        first += messages
        t0 = clock()
        decoded = [cdr.decode_joint_state(d) for d in data]
        t1 = clock()
        angles = [pipeline.mapping.angles(m) for m in decoded]
        t2 = clock()
        for a in angles:
            pipeline.solver.solve(*a)
        t3 = clock()
        pipeline.solver.reset()
        results = [pipeline.handle(m) for m in decoded]     # angles, solve and encoding
        t4 = clock()
        for r in results:
            for pub, d in zip(publishers, (*r.outputs, r.effort, r.grasp)):
                pub.publish(d)
        t5 = clock()
        for name, (a, b) in zip(parts, ((t0, t1), (t1, t2), (t2, t3), (t3, t4), (t4, t5))):
            parts[name].append((b - a) / messages / 1e3)
    out['solver_parts_warm'] = {name: statistics.median(v) for name, v in parts.items()}
    print(json.dumps(out), flush=True)
    solver.destroy_node()
    relay.destroy_node()
    rclpy.shutdown()


# ---------------------------------------------------------------------------------------------
# orchestration
# ---------------------------------------------------------------------------------------------
def _domain_id() -> str:
    """
    Return the ROS_DOMAIN_ID of a run: SOFTFINGER_BENCH_DOMAIN_ID, else a random one in 101-200.

    On a shared machine set it to a domain of your own: a run that meets another's feeder counts
    its inputs too (a negative loss).
    """
    return os.environ.get('SOFTFINGER_BENCH_DOMAIN_ID') or str(random.randint(101, 200))


def _percentile(values, q):
    if not values:
        return float('nan')
    s = sorted(values)
    k = (len(s) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def _cpu_seconds(pid: int) -> float:
    """Return the user + sys time of the process and all its threads [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICK


def _member_command(member: str, executor_name: str, me: str) -> list[str]:
    py = sys.executable
    if member in ('solver', 'solver_nomarkers'):
        return [py, '-m', 'softfinger_ros.nodes.solver_node', '--executor', executor_name,
                '--ros-args',
                '--log-level', 'error', '-r', f'__ns:=/{member}',
                '-r', 'joint_states:=/joint_states',
                *(['-p', 'marker_rate:=0.0'] if member == 'solver_nomarkers' else [])]
    if member == 'solver_base':
        return [py, '-m', 'softfinger_ros.nodes.solver_node', '--executor', executor_name,
                '--ros-args', '--log-level', 'error', '-r', f'__ns:=/{member}',
                '-r', 'joint_states:=/joint_states']
    if member in ('traced', 'traced_base'):
        return [py, me, 'traced', '--namespace', member, '--executor', executor_name]
    if member == 'stability':
        return [py, me, 'stability', '--executor', executor_name]
    return [py, me, 'relay', '--kind', member, '--executor', executor_name]


def one_run(rate: float, duration: float, members: list[str], executor_name: str = 'events',
            load: bool = False) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=_domain_id(),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               RMW_IMPLEMENTATION=os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'),
               PYTHONUNBUFFERED='1')
    me = str(Path(__file__).resolve())
    pose_members = [m for m in members if m in POSE_TOPICS]
    n = int(round(rate * duration))
    busy, procs = [], {}
    try:
        if load:
            busy = [subprocess.Popen([sys.executable, me, 'busy']) for _ in range(os.cpu_count())]
        for m in members:
            member_env = env
            if m.endswith('_base'):         # the package of BASE_TREE shadows this one
                member_env = dict(env, PYTHONPATH=os.pathsep.join(
                    [BASE_TREE, *filter(None, [env.get('PYTHONPATH')])]))
            procs[m] = subprocess.Popen(_member_command(m, executor_name, me), env=member_env,
                                        cwd=ROOT, stdout=subprocess.PIPE if m in WITH_REPORT
                                        else subprocess.DEVNULL, text=True)
        receiver = subprocess.Popen([sys.executable, me, 'receiver', '--members',
                                     ','.join(pose_members), '--expected', str(n),
                                     '--timeout', str(duration + 10.0)],
                                    env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True)
        procs['receiver'] = receiver
        assert receiver.stdout.readline().strip() == 'ready'
        feeder = subprocess.Popen([sys.executable, me, 'feeder', '--rate', str(rate), '--duration',
                                   str(duration), '--subscribers', str(len(members))],
                                  env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True)
        procs['feeder'] = feeder
        assert feeder.stdout.readline().strip() == 'start', 'feeder did not start'
        cpu0 = {m: _cpu_seconds(procs[m].pid) for m in members}
        loadavg = os.getloadavg()[0]
        fed = json.loads(feeder.stdout.readline())
        feeder.wait(timeout=60)
        received = json.loads(receiver.stdout.readline())
        cpu1 = {m: _cpu_seconds(procs[m].pid) for m in members}
        receiver.wait(timeout=30)
        joined, reports = None, {}
        for m in WITH_REPORT:
            if m in procs:
                procs[m].send_signal(signal.SIGINT)
                reports[m] = json.loads(procs[m].stdout.readline() or '{}')
                procs[m].wait(timeout=30)
        joined = reports.get('stability')
    finally:
        for p in list(procs.values()) + busy:
            if p.poll() is None:
                p.send_signal(signal.SIGINT if p not in busy else signal.SIGKILL)
        for p in list(procs.values()) + busy:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    out = {'rate': rate, 'duration': duration, 'executor': executor_name, 'load': load,
           'loadavg': loadavg, 'feeder': fed, 'members': {}}
    for m in members:
        row = {'cpu_us_per_msg': (cpu1[m] - cpu0[m]) / fed['sent'] * 1e6}
        if m in received:
            r = received[m]
            lat_ms = [v / 1e6 for v in r['latency_ns']]
            row.update(received=r['received'], lost=fed['sent'] - r['unique'],
                       p50_ms=_percentile(lat_ms, 0.5), p99_ms=_percentile(lat_ms, 0.99),
                       max_ms=max(lat_ms) if lat_ms else float('nan'))
        if m == 'stability':      # lost: inputs without a grasp_state taken
            row.update(joined, lost=fed['sent'] - joined.get('joined', 0))
        elif m in reports:
            row['trace'] = reports[m]
        out['members'][m] = row
    return out


def _callback_run(messages: int, passes: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=_domain_id(),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               RMW_IMPLEMENTATION=os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), 'callback', '--messages',
                          str(messages), '--passes', str(passes)], env=env, cwd=ROOT,
                         stdout=subprocess.PIPE, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _print_run(r: dict) -> None:
    f = r['feeder']
    print(f"  {r['rate']:.0f} Hz x {r['duration']:.0f} s{' LOADED' if r['load'] else ''}: "
          f"sent {f['sent']} at {f['achieved_rate']:.0f} Hz, load avg {r['loadavg']:.2f}")
    for m, row in r['members'].items():
        text = (f"    {m:>16}: lost {row.get('lost', '-'):>6}  "
                f"cpu {row['cpu_us_per_msg']:7.1f} us/msg")
        if m == 'stability':
            text += f"  received grasp_state {row.get('grasp_state')}"
        if 'p50_ms' in row:
            text += f"  p50 {row['p50_ms']:8.3f} ms  p99 {row['p99_ms']:8.3f} ms"
        print(text, flush=True)
        if 'trace' in row:
            print(f"      trace: {json.dumps(row['trace'])}", flush=True)


def _loss_free_limit(runs: list[dict], member: str) -> float | None:
    """
    Return the highest swept rate at which ``member`` lost nothing, nor at any lower rate.

    At each of those rates the feeder also reached 95 % of the rate; None if there is none.
    """
    limit = None
    for r in sorted(runs, key=lambda r: r['rate']):
        if r['members'][member]['lost'] or r['feeder']['achieved_rate'] < 0.95 * r['rate']:
            break
        limit = r['rate']
    return limit


def _ratio(r: dict, member: str, base: str, key: str) -> float:
    return r['members'][member][key] / r['members'][base][key]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    sub = parser.add_subparsers(dest='role')
    p = sub.add_parser('relay')
    p.add_argument('--kind', default='relay', choices=('relay',
                   'relay3', 'rawrelay', 'rawrelay3', 'rawrelay6', 'relay6', 'rawsolve3'))
    p.add_argument('--executor', default='events')
    p = sub.add_parser('stability')
    p.add_argument('--executor', default='events')
    p = sub.add_parser('traced')
    p.add_argument('--namespace', default='traced')
    p.add_argument('--executor', default='events')
    p = sub.add_parser('feeder')
    p.add_argument('--rate', type=float)
    p.add_argument('--duration', type=float)
    p.add_argument('--subscribers', type=int)
    p = sub.add_parser('receiver')
    p.add_argument('--members')
    p.add_argument('--expected', type=int)
    p.add_argument('--timeout', type=float)
    sub.add_parser('busy')
    p = sub.add_parser('callback')
    p.add_argument('--messages', type=int)
    p.add_argument('--passes', type=int)
    parser.add_argument('--sections', default='sweep,stability,3k,loaded,cpu,callback')
    parser.add_argument('--stability-rate', type=float, default=None,
                        help="[Hz] of the stability section (default: solver's loss-free limit)")
    parser.add_argument('--executor', default='events', choices=('events', 'single'))
    parser.add_argument('--repeat', type=int, default=3, help='runs of 3k, loaded and cpu')
    parser.add_argument('--duration', type=float, default=5.0, help='[s] of 3k and loaded runs')
    parser.add_argument('--cpu-duration', type=float, default=10.0)
    parser.add_argument('--cpu-members', default='solver,relay6,rawrelay6',
                        help='members of the cpu section; also solver_nomarkers (solver_node '
                             'with marker_rate 0) and rawsolve3 (rawrelay3 + the bare solve)')
    parser.add_argument('--sweep', default='1000,2000,3000,4000,5000,6000')
    parser.add_argument('--sweep-duration', type=float, default=4.0)
    parser.add_argument('--callback-messages', type=int, default=2000,
                        help='messages per pass of the callback section')
    parser.add_argument('--callback-passes', type=int, default=7)
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--base', default=None,
                        help='a worktree of the commit to compare with: the members solver_base '
                             'and traced_base run its package (PYTHONPATH)')
    args = parser.parse_args(argv)
    if args.base:
        global BASE_TREE
        BASE_TREE = os.environ['SOFTFINGER_BENCH_BASE'] = str(Path(args.base).resolve())
    if args.role == 'relay':
        return run_relay(args.kind, args.executor)
    if args.role == 'stability':
        return run_stability(args.executor)
    if args.role == 'traced':
        return run_traced(args.namespace, args.executor)
    if args.role == 'feeder':
        return run_feeder(args.rate, args.duration, args.subscribers)
    if args.role == 'receiver':
        return run_receiver(args.members.split(','), args.expected, args.timeout)
    if args.role == 'busy':
        return run_busy()
    if args.role == 'callback':
        return run_callback(args.messages, args.passes)

    sections = args.sections.split(',')
    results = {'cpus': os.cpu_count(), 'executor': args.executor}
    print(f'{os.cpu_count()} CPUs, load average before: {os.getloadavg()[0]:.2f}, '
          f'executor {args.executor}')
    if 'sweep' in sections:
        print('\nrate sweep: solver, relay, rawrelay')
        runs = results['sweep'] = []
        for rate in (float(x) for x in args.sweep.split(',')):
            r = one_run(rate, args.sweep_duration, ['solver', 'relay', 'rawrelay'], args.executor)
            runs.append(r)
            _print_run(r)
        results['max_lossless_rate'] = {m: _loss_free_limit(runs, m)
                                        for m in ('solver', 'relay', 'rawrelay')}
        print(f'  highest loss-free rate (that rate and every lower one without loss): '
              f"{results['max_lossless_rate']}")
    if 'stability' in sections:
        rate = args.stability_rate or results.get('max_lossless_rate', {}).get('solver') or 3000.0
        print(f"\nstability: stability_node taking solver's grasp_state at {rate:.0f} Hz")
        runs = results['stability'] = []
        for _ in range(args.repeat):
            r = one_run(rate, args.sweep_duration, ['solver', 'stability'], args.executor)
            runs.append(r)
            _print_run(r)
    for name, rate, load in (('3k', 3000.0, False), ('loaded', 1000.0, True)):
        if name not in sections:
            continue
        print(f'\n{name}: solver vs relay and rawrelay at {rate:.0f} Hz'
              f"{', one busy process per core' if load else ''}")
        runs = results[name] = []
        for _ in range(args.repeat):
            r = one_run(rate, args.duration, ['solver', 'relay', 'rawrelay'], args.executor, load)
            runs.append(r)
            _print_run(r)
            print(f"    solver/relay: p50 {_ratio(r, 'solver', 'relay', 'p50_ms'):.2f}  "
                  f"p99 {_ratio(r, 'solver', 'relay', 'p99_ms'):.2f}   solver/rawrelay: "
                  f"p50 {_ratio(r, 'solver', 'rawrelay', 'p50_ms'):.2f}  "
                  f"p99 {_ratio(r, 'solver', 'rawrelay', 'p99_ms'):.2f}")
    if 'cpu' in sections:
        members = args.cpu_members.split(',')
        print(f"\ncpu: CPU per input message at 1 kHz, {', '.join(members)}")
        runs = results['cpu'] = []
        for _ in range(args.repeat):
            r = one_run(1000.0, args.cpu_duration, members, args.executor)
            runs.append(r)
            _print_run(r)
            for base in ('relay6', 'rawrelay6', 'relay3', 'rawrelay3'):
                if base in members:
                    print(f'    /{base}: ' + '  '.join(
                        f"{m} {_ratio(r, m, base, 'cpu_us_per_msg'):.2f}"
                        for m in members if m != base))
    if 'callback' in sections:
        print("\ncallback: per-message work of solver_node's serialized callback vs rawrelay3's, "
              'one process, no subscriber')
        results['callback'] = r = _callback_run(args.callback_messages, args.callback_passes)
        for mode in ('warm', 'cold'):
            print(f"  {mode}: solver {r[f'solver_{mode}']:.2f} us/msg, rawrelay3 "
                  f"{r[f'rawrelay3_{mode}']:.2f} us/msg: ratio {r[f'ratio_{mode}']:.2f}, "
                  f"extra {r[f'extra_{mode}']:.2f} us/msg")
        print("  solver's parts (warm): " + ', '.join(
            f'{name} {v:.2f}' for name, v in r['solver_parts_warm'].items()) + ' us/msg')
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == '__main__':
    main()
