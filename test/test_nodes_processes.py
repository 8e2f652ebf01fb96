# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The console scripts as a user runs them.

Start-up errors in one line, -h, the start-up log line, and a clean exit (status 0, no traceback)
on SIGINT and SIGTERM, idle or under a 3 kHz flood from another process, with both executors.
"""
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from sensor_msgs.msg import JointState


BIN = Path(sys.executable).parent
YAML = Path(__file__).resolve().parents[1] / 'config' / 'softfinger.yaml'
FLOOD = Path(__file__).resolve().parent / 'joint_state_flood.py'
BAD_OUTPUT = ('Traceback', 'Exception', 'FATAL', 'RCLError', 'RuntimeError', 'Failed to publish')


class Script:
    """A console script run as a subprocess, its stderr in a file (no pipe to fill)."""

    def __init__(self, tmp_path, name, *args):
        self.log = tmp_path / f'{name}-{len(list(tmp_path.iterdir()))}.log'
        self.file = self.log.open('w')
        self.popen = subprocess.Popen([str(BIN / name), *args], stdout=subprocess.DEVNULL,
                                      stderr=self.file)

    def text(self):
        return self.log.read_text()

    def wait_for(self, text, timeout=90.0):
        deadline = time.monotonic() + timeout
        while text not in self.text():
            assert self.popen.poll() is None, f'exited {self.popen.returncode}: {self.text()}'
            assert time.monotonic() < deadline, f'no {text!r} in {self.text()!r}'
            time.sleep(0.05)

    def stop(self, sig, timeout=60.0):
        self.popen.send_signal(sig)
        try:
            return self.popen.wait(timeout=timeout)
        finally:
            if self.popen.poll() is None:
                self.popen.kill()
                self.popen.wait()
            self.file.close()


def _run(*args, timeout=60):
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize('node', ['solver_node', 'stability_node'])
@pytest.mark.parametrize('text, reason', [
    ('/**:\n  ros__parameters:\n    young_modulus: [\n', 'not a ROS 2 params file'),
    ('/**:\n  ros__parameters:\n    young_modulus: -5.0\n', 'young_modulus out of range'),
    ('/**:\n  ros__parameters:\n    fingertip_radius: 5\n', "expecting type 'DOUBLE'"),
    ('/**:\n  ros__parameters:\n    object_offset: [9.0, 0.0]\n', 'object_offset'),
    ('/**:\n  ros__parameters:\n    x: &a 1.0\n    y: *a\n', 'YAML aliases are not supported'),
])
def test_a_bad_params_file_is_one_line_and_exit_1(tmp_path, node, text, reason):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    run = _run(node, '--ros-args', '--params-file', str(path))
    assert run.returncode == 1
    assert run.stderr.count('\n') == 1 and run.stderr.startswith(f'{node}: error: ')
    assert reason in run.stderr and 'Traceback' not in run.stderr


@pytest.mark.parametrize('node', ['solver_node', 'stability_node'])
def test_help_prints_the_usage_and_starts_nothing(node):
    run = _run(node, '-h')
    assert run.returncode == 0 and run.stdout.startswith(f'usage: {node} ')
    assert '--executor' in run.stdout and '--ros-args' in run.stdout and run.stderr == ''
    bad = _run(node, '--no-such-option')
    assert bad.returncode == 2 and 'unrecognized arguments: --no-such-option' in bad.stderr


def _flooded(ros, flood_seen):
    """Wait until the harness sees the flood (so the nodes under test get it too)."""
    assert ros.spin_until(lambda: len(flood_seen) >= 300, timeout=90.0), len(flood_seen)


@pytest.mark.parametrize('executor', ['events', 'single'])
@pytest.mark.parametrize('loaded', [True, False], ids=['loaded', 'idle'])
def test_every_node_exits_0_on_sigint_and_sigterm(ros, tmp_path, executor, loaded):
    ros_args = ['--executor', executor, '--ros-args', '--params-file', str(YAML)]
    scripts = {(node, sig): Script(tmp_path, node, *ros_args, '-r',
                                   f'__node:={node}_{sig.name.lower()}')
               for node in ('solver_node', 'stability_node')
               for sig in (signal.SIGINT, signal.SIGTERM)}
    flood = None
    try:
        for (node, sig), script in scripts.items():
            # the start-up line: model, joint mapping, topics
            script.wait_for('; subscribes /')
            line = next(text_line for text_line in script.text().splitlines()
                        if '; subscribes /' in text_line)
            assert 'model E=304000 Pa, a=0.02 m' in line and "'right_finger_joint'" in line
            assert ('subscribes /joint_states;' if node == 'solver_node' else
                    'subscribes /grasp_state, /gripper_model, /solver_status, /joint_states;'
                    ) in line
            assert ('publishes /object_pose, /fingertip_displacements, /potential_energy, '
                    '/solver_status' if node == 'solver_node'
                    else 'publishes /diagnostics') in line
        if loaded:
            flood_seen = []
            watcher = ros.node('watcher')
            watcher.create_subscription(JointState, 'fingertip_displacements',
                                        flood_seen.append, 1000)
            flood = subprocess.Popen([sys.executable, str(FLOOD), '3000'],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _flooded(ros, flood_seen)      # both solvers solve and publish at full rate
        for (node, sig), script in scripts.items():
            code = script.stop(sig)
            text = script.text()
            assert code == 0, (node, sig, code, text[-2000:])
            assert not any(bad in text for bad in BAD_OUTPUT), (node, sig, text[-2000:])
    finally:
        if flood is not None:
            flood.kill()
            flood.wait()
        for script in scripts.values():
            if script.popen.poll() is None:
                script.popen.kill()
                script.popen.wait()
