# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes on bag time: ``softfinger play --clock --rate 4`` into nodes started with use_sim_time.

The bag is a whole robot's /joint_states at 50 Hz for 20 s of bag time: the finger joints hold a
grasp for the first 4 s, then only an arm joint goes on (the gripper's driver stopped, the arm's
joint_state_broadcaster did not), so /clock advances while the finger joints go stale. Played four
times faster than recorded, every period and timeout must be one of bag time: solver_node's
``status_period`` heartbeat, stability_node's ``diagnostics_rate`` and ``stale_timeout`` (STALE),
manipulation_node's ``joint_state_timeout`` (the age of the latest joint state it reports). On
the wall clock each would come four times later in bag time.
"""
import os
from pathlib import Path
import re
import subprocess
import sys

from builtin_interfaces.msg import Time
from conftest import ConsoleScript, PROCESS_TIMEOUT
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from softfinger_ros import contract
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.logic.message_conversion import stamp_to_ns


BIN = Path(sys.executable).parent
YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
NS = f'/simtime_{os.getpid()}'
T0 = 1000 * 10**9            # [ns] the bag's first stamp: far from the wall clock and from 0
DURATION = 20.0              # [s] of bag time
FINGERS_UNTIL = 4.0          # [s] the finger joints are in the messages before this
RATE = 50.0                  # [Hz] of the bag's /joint_states
SPEED = 4.0                  # softfinger play --rate
PERIOD = 2.0                 # [s] status_period and 1 / diagnostics_rate
STALE_TIMEOUT = 3.0          # [s] stability_node
JOINT_STATE_TIMEOUT = 1.5    # [s] manipulation_node
CLOSED = 0.14                # [rad] both fingers: a valid symmetric grasp
LAG = 3.0                    # [s] of bag time (0.75 s of wall time) a loaded machine's nodes
# may lag the player by; on the wall clock every timeout would be 4 times longer, 9 s more here
JITTER = 1.5                 # [s] of bag time a timer may fire late by on a loaded machine
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _time(seconds: int) -> Time:
    return Time(sec=seconds, nanosec=0)


def _write_bag(path: Path) -> int:
    """Return the stamp [ns] of the last message with the finger joints."""
    topic = f'{NS}/joint_states'
    last = None
    with BagWriter(path) as bag:
        bag.add_topic(topic, msg_schemas.JOINT_STATE)
        for k in range(int(DURATION * RATE) + 1):
            stamp = T0 + round(k * 1e9 / RATE)
            fingers = k / RATE < FINGERS_UNTIL
            names = ((contract.RIGHT_JOINT, contract.LEFT_JOINT, 'arm_joint') if fingers
                     else ('arm_joint',))
            positions = (CLOSED, CLOSED, 0.3) if fingers else (0.3,)
            header = cdr.Header(cdr.Time(*divmod(stamp, 10**9)), '')
            bag.write(topic, cdr.encode_joint_state(
                cdr.JointState(header, names, positions, (), ())), stamp)
            if fingers:
                last = stamp
    return last


def _statuses(arrays, name):
    """Return (stamp [s], status) of every status ``name`` on or after the bag's start."""
    return [(stamp_to_ns(a.header.stamp) * 1e-9, s) for a in arrays for s in a.status
            if s.name == name and stamp_to_ns(a.header.stamp) >= T0]


def _periods(stamps, after):
    return [b - a for a, b in zip(stamps, stamps[1:]) if a >= after]


def _assert_period(stamps, after, minimum, what):
    """Every interval near PERIOD (a late tick is late once: the timer keeps its phase)."""
    periods = _periods(stamps, after)
    assert len(periods) >= minimum, (what, stamps)
    assert all(abs(p - PERIOD) < JITTER for p in periods), (what, stamps)
    assert abs(sum(periods) / len(periods) - PERIOD) < 0.25, (what, stamps)


def test_periods_and_timeouts_run_in_bag_time(ros, tmp_path):
    bag = tmp_path / 'sim_time.mcap'
    last_fingers = _write_bag(bag) * 1e-9
    common = ['--ros-args', '--params-file', str(YAML), '-r', f'__ns:={NS}',
              '-p', 'use_sim_time:=true']
    extras = {'solver_node': ['-p', f'status_period:={PERIOD}'],
              'stability_node': ['-p', f'diagnostics_rate:={1 / PERIOD}',
                                 '-p', f'stale_timeout:={STALE_TIMEOUT}'],
              'manipulation_node': ['-p', f'diagnostics_rate:={1 / PERIOD}',
                                    '-p', f'joint_state_timeout:={JOINT_STATE_TIMEOUT}']}
    nodes = {name: ConsoleScript(tmp_path / f'{name}.log', name, *common, *extra)
             for name, extra in extras.items()}
    player = None
    try:
        probe = ros.node('sim_time_probe')
        diagnostics, solver_status = [], []
        probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, diagnostics.append, 1000)
        probe.create_subscription(DiagnosticArray, f'{NS}/{contract.SOLVER_STATUS}',
                                  solver_status.append, LATCHED)

        def ready():
            assert all(s.popen.poll() is None for s in nodes.values()), {
                n: s.log.read_text()[-2000:] for n, s in nodes.items()}
            return (probe.count_subscribers(f'{NS}/joint_states') >= 3
                    and probe.count_subscribers(contract.CLOCK) >= 3
                    and probe.count_publishers(contract.DIAGNOSTICS) >= 2)
        assert ros.spin_until(ready, timeout=PROCESS_TIMEOUT)
        player = subprocess.Popen(
            [str(BIN / 'softfinger'), 'play', str(bag), '--clock', '--rate', str(SPEED),
             '--wait-subscribers', '120', '--min-subscribers', '3'],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert ros.spin_until(lambda: player.poll() is not None, timeout=PROCESS_TIMEOUT)
        assert player.returncode == 0, player.communicate()[0]
        # the last /diagnostics of bag time in flight reach the probe
        ros.spin_until(lambda: False, timeout=1.0)
    finally:
        if player is not None and player.poll() is None:
            player.kill()
            player.communicate()
        logs = {name: script.stop()[1] for name, script in nodes.items()}
    for name, text in logs.items():
        assert 'Traceback' not in text, (name, text[-3000:])
    end = T0 * 1e-9 + DURATION

    # solver_status: the heartbeat every status_period of bag time, stamped in bag time
    heartbeats = [t for t, _ in _statuses(solver_status, f'{NS[1:]}/solver_node: solver')]
    assert heartbeats and max(heartbeats) <= end + 0.1, heartbeats
    _assert_period(heartbeats, last_fingers + 0.5, 5, 'solver_status')

    # stability_node: /diagnostics every 1 / diagnostics_rate of bag time
    well = _statuses(diagnostics, f'{NS[1:]}/stability_node: energy well')
    _assert_period([t for t, _ in well], T0 * 1e-9 + 0.5, 7, 'stability_node')
    # ... OK while the finger joints come, STALE stale_timeout of bag time after the last one
    assert any(s.level == DiagnosticStatus.OK and t < last_fingers + STALE_TIMEOUT
               for t, s in well), [(t, s.level, s.message) for t, s in well]
    stale = [t for t, s in well if s.level == DiagnosticStatus.STALE and t > last_fingers]
    assert stale, [(t, s.level, s.message) for t, s in well]
    first = min(stale)
    # (LAG: the nodes may take the last finger joints a little after the player sent them)
    assert STALE_TIMEOUT - 0.1 <= first - last_fingers <= STALE_TIMEOUT + PERIOD + LAG, (
        first - last_fingers)
    assert all(s.level == DiagnosticStatus.STALE for t, s in well if t >= first)
    assert all(s.level != DiagnosticStatus.STALE for t, s in well
               if T0 * 1e-9 + PERIOD + LAG <= t < last_fingers + STALE_TIMEOUT - 0.1)
    silences = [(t - last_fingers, float(re.search(r'for ([0-9.]+) s', s.message).group(1)))
                for t, s in well if t >= first]
    assert all(-LAG <= said - age <= 0.1 for age, said in silences), silences

    # manipulation_node: the latest joint state's age, in bag time, past joint_state_timeout
    manipulation = _statuses(diagnostics, f'{NS[1:]}/manipulation_node: manipulation')
    ages = [(t - last_fingers, re.search(r'latest joint state is ([0-9.]+) s old', s.message))
            for t, s in manipulation]
    assert all(found is None for age, found in ages if age < JOINT_STATE_TIMEOUT - 0.1), ages
    late = [(age, float(found.group(1))) for age, found in ages if age >= 6.0]
    assert len(late) >= 3, [(t, s.message) for t, s in manipulation]
    assert all(found is not None for age, found in ages if age >= JOINT_STATE_TIMEOUT + LAG)
    # on the wall clock the age would be a quarter of this
    assert all(-LAG <= said - age <= 0.1 for age, said in late), late


def test_a_clock_that_goes_back_restarts_the_silence_and_the_rate_limits(ros):
    """A bag played again (``--loop``) turns /clock back: nothing may wait for the old time."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from softfinger_ros.logic.status_reporting import CheckReport, StatusCheck, StatusReporter
    from softfinger_ros.nodes.stability_node import StabilityNode

    node = ros.add(StabilityNode(context=ros.context, parameter_overrides=[
        Parameter('use_sim_time', value=True),
        Parameter('stale_timeout', value=STALE_TIMEOUT)]))
    probe = ros.node('clock_source')
    clock = probe.create_publisher(Clock, contract.CLOCK, 10)
    status = probe.create_publisher(DiagnosticArray, contract.SOLVER_STATUS, LATCHED)
    ros.wait_matched(clock, status)

    def at(seconds):
        clock.publish(Clock(clock=_time(seconds)))
        assert ros.spin_until(lambda: node.get_clock().now().nanoseconds == seconds * 10**9)
        return node.evaluation_context()

    def progress(inputs):       # the solver reports more inputs: a sign of life
        msg = DiagnosticArray(status=[DiagnosticStatus(name='solver_node: solver')])
        msg.status[0].values = [KeyValue(key='inputs received', value=str(inputs))]
        status.publish(msg)
        assert ros.spin_until(lambda: node._inputs_seen == inputs)

    at(1000)
    progress(1)
    progress(2)
    assert not at(1001).stale and at(1001).silence == pytest.approx(1.0)
    assert at(1010).stale and at(1010).silence == pytest.approx(10.0)
    back = at(500)                       # played again: silent from here, not for -500 s
    assert not back.stale and back.silence == 0.0
    assert not at(502).stale and at(504).stale and at(504).silence == pytest.approx(4.0)

    # a rate-limited status (wrench_period's kind) is evaluated again after the clock went back
    now, runs = [1000.0], []
    reporter = StatusReporter('n', 'hw', [StatusCheck('slow', lambda ctx: runs.append(now[0])
                                                      or CheckReport(), min_period=100.0,
                                                      needs_state=False)], clock=lambda: now[0])
    for t in (1000.0, 1050.0, 400.0, 450.0, 500.0):
        now[0] = t
        reporter.evaluate(node.evaluation_context())
    assert runs == [1000.0, 400.0, 500.0]

    # and the second-publisher warning ends when the clock goes back past its switch
    from softfinger_ros.logic.publisher_sources import SourceSwitches
    sources = SourceSwitches(clock=lambda: 1000.0)
    assert [sources.add(*a) for a in ((0.0, 0.0), (0.2, 0.2), (0.0, 0.0))] == [False, False, True]
    assert sources.active(1001.0) and not sources.active(1003.0) and not sources.active(400.0)
