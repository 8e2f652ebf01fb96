# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
play and record over live rclpy topics, and the full pipeline against offline process.

play and record run as subprocesses of the console script; the pipeline is play -> solver_node
+ stability_node -> record. record subscribes before it says it is recording, prints its
progress when something changes and at the end, and takes -a/--all and -e/--regex.
"""
import os
from pathlib import Path
import queue
import re
import signal
import subprocess
import sys
import threading
import time

from conftest import PROCESS_TIMEOUT
from mcap.reader import make_reader
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from softfinger_ros.io import cdr
from softfinger_ros.io.bag_reader import BagError, BagReader
from softfinger_ros.tools.process import process_bag


ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'swing_sequence.mcap'
BIN = Path(sys.executable).parent
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class Proc:
    """A subprocess whose stderr lines are collected by a thread, so tests can wait on them."""

    def __init__(self, *args):
        self.popen = subprocess.Popen([str(a) for a in args], stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True, env=os.environ.copy())
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.popen.stderr:
            self.lines.put(line.rstrip('\n'))

    def wait_line(self, predicate, timeout=PROCESS_TIMEOUT):
        """
        Return the first stderr line that matches.

        The line may have been seen before or arrive within ``timeout``.
        """
        for line in self.seen:
            if predicate(line):
                return line
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                if self.popen.poll() is not None and self.lines.empty():
                    break
                continue
            self.seen.append(line)
            if predicate(line):
                return line
        raise AssertionError(f'no matching line within {timeout} s; stderr: {self.seen[-10:]}')

    def stop(self, sig=signal.SIGINT, timeout=PROCESS_TIMEOUT):
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        return self.popen.wait(timeout=timeout)

    def kill(self):
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait()


def recording(line):
    """Return whether ``line`` is the recorder's announcement that it records."""
    return line.startswith('softfinger record: recording ')


def final_counts(recorder):
    """Return the recorder's last line (at the end): {topic: count}."""
    line = recorder.wait_line(lambda text: re.match(r'softfinger record: \d+ messages \(', text))
    inside = line[line.index('(') + 1:-1]
    return {t: int(n) for t, n in (item.rsplit(' ', 1) for item in inside.split(', ') if item)}


def bag_payloads(path, topic):
    with BagReader(path) as reader:
        return [(m.log_time, bytes(m.data)) for m in reader.messages({topic})]


def publish_times(path, topic):
    """Return the publish times [ns] the recorder stored: the publisher's source timestamps."""
    with BagReader(path) as reader:
        return [m.publish_time for m in reader.messages({topic})]


def read_by_rosbags(path):
    with AnyReader([Path(path)], default_typestore=TYPESTORE) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages()]


@pytest.fixture
def procs():
    started = []
    yield lambda *args: started.append(Proc(*args)) or started[-1]
    for proc in started:
        proc.kill()


def test_play_into_record_round_trip_with_clock(tmp_path, procs):
    out = tmp_path / 'recorded.mcap'
    recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/joint_states', '/clock',
                     '--max-messages', 2 * 1191)
    # play waits for the recorder to subscribe to both topics: none lost
    player = procs(BIN / 'softfinger', 'play', BUNDLED, '--rate', '4', '--clock',
                   '--wait-subscribers', str(PROCESS_TIMEOUT))
    assert player.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    assert recorder.popen.wait(timeout=PROCESS_TIMEOUT) == 0     # stops at --max-messages
    assert final_counts(recorder) == {'/joint_states': 1191, '/clock': 1191}
    # progress only when something changes and at the end: a handful of lines, not one per flush
    assert len(recorder.seen) < 10, recorder.seen
    original = bag_payloads(BUNDLED, '/joint_states')
    recorded = bag_payloads(out, '/joint_states')
    assert [data for _, data in recorded] == [
        data for _, data in original]     # none lost, in order
    # the timing play published with (the source timestamps the recorder stored, not its own
    # receive times, which a loaded recorder stretches): the bag's spacing divided by the rate
    published = publish_times(out, '/joint_states')
    due = [(t - original[0][0]) / 4 for t, _ in original]
    lateness = [(p - published[0] - d) / 1e9 for p, d in zip(published, due)]
    assert max(abs(x) for x in lateness) < 0.5, (min(lateness), max(lateness))
    clocks = [cdr.decode_clock(data) for _, data in bag_payloads(out, '/clock')]
    assert [c.sec * 10**9 + c.nanosec for c in clocks] == [t for t, _ in original]
    messages = read_by_rosbags(out)     # an independent reader agrees
    assert sum(1 for topic, _, _ in messages if topic == '/joint_states') == 1191
    with open(out, 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == 2 * 1191


def test_record_stopped_by_sigint_leaves_a_valid_bag(tmp_path, procs, ros):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    seen = []
    ros.node('probe').create_subscription(JointState, '/joint_states', seen.append,
                                          qos_profile_sensor_data)
    out = tmp_path / 'stopped.mcap'
    recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/joint_states')
    recorder.wait_line(recording)
    player = procs(BIN / 'softfinger', 'play', BUNDLED, '--rate', '5', '--loop')
    # the recorder is matched to the player (discovery between those two processes can take
    # longer than this probe's: a stop before it left an empty bag once), then the stream runs:
    # the recorder's subscription gets what this one gets
    recorder.wait_line(lambda line: line == 'softfinger record: /joint_states: 1 publisher(s)')
    matched = len(seen)
    assert ros.spin_until(lambda: len(seen) >= matched + 400, timeout=PROCESS_TIMEOUT), len(seen)
    assert recorder.stop(signal.SIGINT) == 0            # mid-stream
    assert player.stop(signal.SIGINT) == 0
    recorded = bag_payloads(out, '/joint_states')
    assert len(recorded) >= 200 and final_counts(recorder) == {'/joint_states': len(recorded)}
    known = {data for _, data in bag_payloads(BUNDLED, '/joint_states')}
    assert all(data in known for _, data in recorded)
    with open(out, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert summary.statistics.message_count == len(recorded)
    assert f'message_count: {len(recorded)}' in metadata['rosbag2']['serialized_metadata']
    assert len(read_by_rosbags(out)) == len(recorded)


def test_live_pipeline_gives_the_values_of_process(tmp_path, procs):
    """Play -> solver_node, stability_node -> record, against process of the same bag."""
    params = ROOT / 'config' / 'softfinger.yaml'
    outputs = ['/object_pose', '/fingertip_displacements', '/potential_energy',
               '/predicted_effort']
    procs(BIN / 'solver_node', '--ros-args', '--params-file', params)
    procs(BIN / 'stability_node', '--ros-args', '--params-file', params)
    offline = tmp_path / 'offline.mcap'
    summary = process_bag(BUNDLED, offline, params_file=params)
    live, diagnostics_bag = tmp_path / 'live.mcap', tmp_path / 'diagnostics.mcap'
    # the outputs: the recorder stops when it has every one of them
    recorder = procs(BIN / 'softfinger', 'record', live, '--topics', *outputs,
                     '--max-messages', sum(summary.written[t] for t in outputs))
    diagnostics = procs(BIN / 'softfinger', 'record', diagnostics_bag, '--topics', '/diagnostics')
    for topic in outputs:                 # the nodes are up and matched to the recorder
        recorder.wait_line(lambda line, t=topic: line == f'softfinger record: {t}: 1 '
                           'publisher(s)')
    diagnostics.wait_line(lambda line: line.endswith('/diagnostics: 1 publisher(s)'))
    # both nodes subscribe to /joint_states
    player = procs(BIN / 'softfinger', 'play', BUNDLED, '--rate', '2', '--min-subscribers', '2',
                   '--wait-subscribers', str(PROCESS_TIMEOUT))
    assert player.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    assert recorder.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    assert diagnostics.stop() == 0
    for topic in outputs:
        live_msgs = [data for _, data in bag_payloads(live, topic)]
        offline_msgs = [data for _, data in bag_payloads(offline, topic)]
        assert len(live_msgs) == len(offline_msgs) == summary.written[topic]     # none lost
        # same values for the same stamps (rclpy may leave padding bytes uninitialised: decode)
        decode = cdr.decode_pose_stamped if topic == '/object_pose' else (
            cdr.decode_float64 if topic == '/potential_energy' else cdr.decode_joint_state)
        assert [decode(d) for d in live_msgs] == [decode(d) for d in offline_msgs]
    diagnostics = [cdr.decode_diagnostic_array(d)
                   for _, d in bag_payloads(diagnostics_bag, '/diagnostics')]
    assert diagnostics and {s.name for d in diagnostics for s in d.status} >= {
        'stability_node: energy well', 'stability_node: solver'}


def test_play_offers_the_recorded_qos_and_only_the_chosen_topics(tmp_path, procs):
    from softfinger_ros.contract import QosSpec
    from softfinger_ros.io import msg_schemas
    from softfinger_ros.io.bag_writer import BagWriter
    from softfinger_ros.io.qos_yaml import parse_profiles

    bag = tmp_path / 'latched.mcap'
    latched = QosSpec(history='keep_last', depth=1, reliability='reliable',
                      durability='transient_local')
    with BagWriter(bag) as writer:
        writer.add_topic('/latched', msg_schemas.FLOAT64, [latched])
        writer.add_topic('/other', msg_schemas.FLOAT64)
        for i in range(20):
            writer.write('/latched', cdr.encode_float64(float(i)), 10**9 + i * 10**7)
            writer.write('/other', cdr.encode_float64(-1.0), 10**9 + i * 10**7 + 1)
    out = tmp_path / 'replayed.mcap'
    recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/latched', '/other',
                     '--max-messages', 20)
    player = procs(BIN / 'softfinger', 'play', bag, '--topics', '/latched',
                   '--wait-subscribers', str(PROCESS_TIMEOUT))
    assert player.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    assert recorder.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    with BagReader(out) as reader:
        values = [cdr.decode_float64(m.data) for m in reader.messages()]
        [channel] = reader.channels.values()
    assert values == [float(i) for i in range(20)]            # /other was not played
    [offer] = parse_profiles(channel.metadata['offered_qos_profiles'])
    assert (offer.reliability, offer.durability) == ('reliable', 'transient_local')


# README's main job, as the README writes it (test_docs_commands checks that it is, and leaves
# it to this test: one run of the demo instead of two); its options are the README's too
MAIN_COMMAND = ('bash', 'scripts/demo.sh')


@pytest.mark.timeout(4 * PROCESS_TIMEOUT)     # about 60 s quiet; many process starts loaded
def test_pipeline_main_command(tmp_path):
    env = dict(os.environ, SOFTFINGER_VENV=sys.prefix)     # the venv of this test run
    result = subprocess.run([*MAIN_COMMAND, '--out', str(tmp_path), '--rate', '4',
                             '--timeout', str(PROCESS_TIMEOUT)], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=3.5 * PROCESS_TIMEOUT)
    assert result.returncode == 0, result.stderr[-2000:] + result.stdout[-1500:]
    out = result.stdout
    assert out.count('identical') == 3 and 'DIFFERENT' not in out
    assert '3 clockwise #3' in out and '1 close' in out
    # the swing stays a valid, stable grasp: each task's last level while the solver was live is
    # OK (a loaded machine can take longer than stale_timeout, 3 s, from the last output to the
    # stop, so the very last status may be STALE: "no solver output for ...")
    levels = {}
    for topic, _, msg in read_by_rosbags(tmp_path / 'live_outputs.mcap'):
        for status in msg.status if topic == '/diagnostics' else ():
            levels.setdefault(status.name, []).append((status.level, status.message))
    for task in ('energy well', 'solver', 'contact stiffness', 'slip/roll', 'manipulability',
                 'generable wrench'):
        assert f'stability_node: {task} ' in out, task
        seen = levels[f'stability_node: {task}']
        live = [level for level, message in seen
                if not (level == 3 and message.startswith('no solver output'))]    # 3: STALE
        assert live and live[-1] == 0, (task, seen[-5:])                           # 0: OK
    # the manipulation part: achieved values (from solver_node) equal to the goals, the refusal
    for goal, theta in (('F 30 N', '0.0000'), ('θ_obj +1.000°', '1.0000'),
                        ('θ_obj -1.000°', '-1.0000'), ('θ_obj +0.000°', '0.0000')):
        assert re.search(rf'{re.escape(goal)} +reached +-?{re.escape(theta)} +30\.0000', out), goal
    assert re.search(r'θ_obj \+5\.000° +refused', out)
    assert 'outside the reachable range [-2.349, +2.349] deg at 30 N' in out
    for name in ('fig10.png', 'timeseries.png', 'fig5_energy_vs_orientation.png',
                 'manipulation.png', 'live_outputs.mcap', 'offline_outputs.mcap', 'swing.gif',
                 'grasp.png'):
        assert (tmp_path / name).stat().st_size > 10_000


def test_pipeline_main_command_fails_in_one_line_on_a_bad_bag(tmp_path, capsys):
    from softfinger_ros.tools.demo import main

    missing = tmp_path / 'missing.mcap'
    assert main(['--bag', str(missing), '--out', str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and err.startswith('softfinger_ros.tools.demo: error: ')
    assert str(missing) in err and 'cannot open' in err


def test_record_takes_any_installed_type_with_rosbag2s_schema(tmp_path, procs):
    from mcap_ros2._dynamic import serialize_dynamic
    from softfinger_ros.io import msg_schemas
    from softfinger_ros.io.bag_writer import BagWriter

    imu = 'sensor_msgs/msg/Imu'
    definition, type_hash = msg_schemas.installed_schema(imu)
    assert type_hash.startswith('RIHS01_') and definition.count('\nMSG: ') == 4
    encode = serialize_dynamic(imu, definition)[imu]
    bag = tmp_path / 'imu.mcap'
    with BagWriter(bag) as writer:
        writer.add_topic('/imu', imu, definition=definition, type_hash=type_hash)
        for i in range(10):
            writer.write('/imu',
                         encode({'header': {'stamp': {'sec': 1, 'nanosec': i}, 'frame_id': 'imu'},
                                 'linear_acceleration': {'x': float(i), 'y': 0.0, 'z': 9.8}}),
                         10**9 + i * 10**7)
    out = tmp_path / 'recorded.mcap'
    recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/imu', '--max-messages', 10)
    player = procs(BIN / 'softfinger', 'play', bag, '--wait-subscribers', str(PROCESS_TIMEOUT))
    assert player.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    assert recorder.popen.wait(timeout=PROCESS_TIMEOUT) == 0
    messages = read_by_rosbags(out)
    assert [m.linear_acceleration.x for _, _, m in messages] == [float(i) for i in range(10)]
    with BagReader(out) as reader:
        list(reader.messages())
        [channel] = reader.channels.values()
    assert channel.schema.data.decode() == definition
    assert channel.metadata['topic_type_hash'] == type_hash


ONE_SHOT = Path(__file__).resolve().parent / 'one_shot_publisher.py'


def test_a_one_shot_message_right_after_the_announcement_is_recorded(tmp_path, procs):
    """The recorder subscribes, then says it records: a goal sent at that line is in the bag."""
    publisher = subprocess.Popen([sys.executable, str(ONE_SHOT), '/one_shot_goal', '2.5'],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert publisher.stdout.readline().strip() == 'ready'
        out = tmp_path / 'one_shot.mcap'
        recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/one_shot_goal',
                         '--discovery-timeout', '60')      # its start and discovery, loaded
        line = recorder.wait_line(recording)
        assert '/one_shot_goal' in line and 'waiting' not in line, line
        publisher.stdin.write('go\n')        # at once, as a user would
        publisher.stdin.flush()
        assert publisher.stdout.readline().strip() == 'published'
        assert publisher.wait(timeout=30) == 0
        assert recorder.stop() == 0
    finally:
        if publisher.poll() is None:
            publisher.kill()
            publisher.wait()
    assert [cdr.decode_float64(d) for _, d in bag_payloads(out, '/one_shot_goal')] == [2.5]


def test_record_all_and_by_regex_like_ros2_bag(tmp_path, procs, ros):
    from rclpy.duration import Duration
    from std_msgs.msg import Float64

    node = ros.node('sources')
    pubs = {topic: node.create_publisher(Float64, topic, 10)
            for topic in ('/rec_a/x', '/rec_b/y', '/rec_a/_hidden')}
    all_bag, regex_bag = tmp_path / 'all.mcap', tmp_path / 'regex.mcap'
    everything = procs(BIN / 'softfinger', 'record', all_bag, '-a')
    chosen = procs(BIN / 'softfinger', 'record', regex_bag, '--regex', '^/rec_a/')
    for recorder in (everything, chosen):
        recorder.wait_line(recording)
    assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()))
    for k in range(5):
        for pub in pubs.values():
            pub.publish(Float64(data=float(k)))
    for pub in pubs.values():
        pub.wait_for_all_acked(Duration(seconds=10))
    assert everything.stop() == 0 and chosen.stop() == 0
    with BagReader(all_bag) as reader:
        recorded = {c.topic for c in reader.all_channels()}
    assert {'/rec_a/x', '/rec_b/y'} <= recorded and '/rec_a/_hidden' not in recorded
    for topic in ('/rec_a/x', '/rec_b/y'):
        assert [cdr.decode_float64(d) for _, d in bag_payloads(all_bag, topic)] == [
            0.0, 1.0, 2.0, 3.0, 4.0]
    with BagReader(regex_bag) as reader:
        assert {c.topic for c in reader.all_channels()} == {'/rec_a/x', '/rec_a/_hidden'}
    assert len(bag_payloads(regex_bag, '/rec_a/_hidden')) == 5    # a name asked for by pattern


def test_record_without_a_selection_is_a_usage_error(tmp_path):
    """One of --topics, -a, -e, and only one, as ros2 bag record takes them."""
    run = subprocess.run([str(BIN / 'softfinger'), 'record', str(tmp_path / 'x.mcap')],
                         capture_output=True, text=True, timeout=60)
    # bad usage, as argparse reports it (status 2), before anything is started
    assert run.returncode == 2 and run.stderr.startswith('usage: softfinger record ')
    assert ('error: one of the arguments --topics -a/--all -e/--regex is required'
            in run.stderr.splitlines()[-1])
    assert not (tmp_path / 'x.mcap').exists()
    both = subprocess.run([str(BIN / 'softfinger'), 'record', str(tmp_path / 'x.mcap'), '-a',
                           '-e', '/joint'], capture_output=True, text=True, timeout=60)
    assert both.returncode == 2
    assert 'argument -e/--regex: not allowed with argument -a/--all' in both.stderr


def _kept_log_times(path):
    """Return {topic: [log times]} of what a killed recording kept (read up to its damage)."""
    kept: dict[str, list[int]] = {}
    reader = BagReader(path)
    try:
        for message in reader.messages():
            kept.setdefault(message.channel.topic, []).append(message.log_time)
    except BagError:        # a killed recording ends in a cut chunk or without a summary
        pass
    finally:
        reader.close()
    return kept


def test_a_killed_recorder_keeps_every_topic_up_to_the_last_half_second(tmp_path, procs, ros):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    node = ros.node('kill_probe')
    seen = []
    node.create_subscription(JointState, '/joint_states', seen.append, qos_profile_sensor_data)
    slow = node.create_publisher(Float64, '/kill_probe/slow', 10)
    node.create_timer(0.02, lambda: slow.publish(Float64(data=1.0)))       # 50 Hz
    procs(sys.executable, ROOT / 'test' / 'joint_state_flood.py', '1000')  # 1 kHz
    out = tmp_path / 'new' / 'folder' / 'killed.mcap'       # parents made, as ros2 bag record
    recorder = procs(BIN / 'softfinger', 'record', out, '--topics', '/joint_states',
                     '/kill_probe/slow')
    for topic in ('/joint_states', '/kill_probe/slow'):
        recorder.wait_line(lambda line, t=topic: line.startswith(f'softfinger record: {t}: 1 '))
    recorder.wait_line(recording)
    assert ros.spin_until(lambda: len(seen) >= 3000, timeout=PROCESS_TIMEOUT), len(seen)
    start = len(seen)
    assert ros.spin_until(lambda: len(seen) >= start + 3000, timeout=PROCESS_TIMEOUT)
    killed = time.time_ns()     # the recorder's log times are its ROS (wall) clock
    recorder.popen.send_signal(signal.SIGKILL)
    recorder.popen.wait(timeout=PROCESS_TIMEOUT)
    kept = _kept_log_times(out)
    counts = {t: len(v) for t, v in kept.items()}
    assert set(kept) == {'/joint_states', '/kill_probe/slow'}, counts
    assert len(kept['/joint_states']) >= 2000
    for topic, times in kept.items():
        # flushed every 0.5 s by the writer as messages come; 0.5 s more for a loaded machine
        assert (killed - max(times)) / 1e9 < 1.0, (topic, (killed - max(times)) / 1e9)
