# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
colcon builds both packages into a temporary workspace and `ros2 run` would find what it installed.

The workspace is laid out as an apt user's (docs/nodes.md): the repository in src/softfinger_ros,
softfinger_msgs nested in it, found through the workspace's colcon_defaults.yaml. An installed
executable starts, joins the graph and stops cleanly on SIGINT; the installed manipulation_node
serves its action with the installed interfaces.
"""
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys

from conftest import PROCESS_TIMEOUT
import pytest


ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'softfinger_ros'
MSGS = 'softfinger_msgs'
# docs/nodes.md, "Building with colcon": colcon stops at the repository's package.xml, so the
# workspace names the nested interface package as a second base path
COLCON_DEFAULTS = ''.join(f'{verb}: {{base-paths: [src, src/softfinger_ros/softfinger_msgs]}}\n'
                          for verb in ('build', 'test', 'list'))
IGNORE = shutil.ignore_patterns('.venv', '.git', 'out', 'build', 'install', 'log', '__pycache__',
                                '*.egg-info', '.pytest_cache')


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    colcon = Path(sys.executable).parent / 'colcon'
    if not colcon.exists():
        colcon = shutil.which('colcon')
    assert colcon, 'colcon (colcon-common-extensions, requirements.txt) is not installed'
    work = tmp_path_factory.mktemp('colcon')
    shutil.copytree(ROOT, work / 'src' / PACKAGE, ignore=IGNORE)
    (work / 'colcon_defaults.yaml').write_text(COLCON_DEFAULTS)
    venv = Path(sys.prefix)
    env = {k: v for k, v in os.environ.items() if k not in (
        'PYTHONPATH', 'CMAKE_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'AMENT_CURRENT_PREFIX',
        'LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}", AMENT_PREFIX_PATH=str(venv))
    listed = subprocess.run([str(colcon), '--log-base', str(work / 'log'), 'list', '--names-only'],
                            cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert sorted(listed.stdout.split()) == [MSGS, PACKAGE], listed.stdout + listed.stderr
    done = subprocess.run([str(colcon), '--log-base', str(work / 'log'), 'build',
                           '--build-base', str(work / 'build'),
                           '--install-base', str(work / 'install'), '--event-handlers',
                           'console_direct-', '--cmake-args', '-DBUILD_TESTING=OFF',
                           f"-DPython3_EXECUTABLE={venv / 'bin' / 'python3'}"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return work / 'install'


def _site_packages(prefix: Path) -> Path:
    found = sorted(prefix.glob('lib/python3*/site-packages'))
    assert found, f'no site-packages under {prefix}'
    return found[0]


def _env(prefix: Path) -> dict:
    """Return the environment of the installed packages (what install/setup.bash sets)."""
    env = dict(os.environ)
    msgs = prefix.parent / MSGS
    for key, paths in (('AMENT_PREFIX_PATH', [prefix, msgs]),
                       ('PYTHONPATH', [_site_packages(prefix), _site_packages(msgs)]),
                       ('LD_LIBRARY_PATH', [msgs / 'lib'])):
        env[key] = os.pathsep.join([*map(str, paths), *filter(None, [env.get(key, '')])])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def test_install_layout_is_what_ros2_run_expects(installed):
    prefix = installed / PACKAGE
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    assert '<name>softfinger_ros</name>' in (
        prefix / 'share' / PACKAGE / 'package.xml').read_text()
    for name in ('softfinger.yaml', 'softfinger.rviz', 'softfinger.foxglove.json'):
        assert (prefix / 'share' / PACKAGE / 'config' / name).is_file(), name
    urdf = prefix / 'share' / PACKAGE / 'urdf' / 'softfinger_gripper.urdf'
    assert urdf.read_text() == (ROOT / 'urdf' / 'softfinger_gripper.urdf').read_text()
    assert (prefix / 'share' / PACKAGE / 'urdf' / 'meshes' / 'hemisphere.stl').is_file()
    for exe in ('solver_node', 'stability_node'):
        path = prefix / 'lib' / PACKAGE / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    # ros2 run resolves the package prefix through the ament index
    out = subprocess.run([sys.executable, '-c',
                          'from ament_index_python.packages import get_package_prefix as g;'
                          "import softfinger_ros; print(g('softfinger_ros'));"
                          ' print(softfinger_ros.__file__)'],
                         env=_env(prefix), cwd=installed, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    found_prefix, module = out.stdout.split()
    assert Path(found_prefix) == prefix
    assert Path(module).is_relative_to(prefix)          # the installed copy, not the source tree


@pytest.mark.parametrize('exe, node_name', [('solver_node', 'solver_node'),
                                            ('stability_node', 'stability_node'),
                                            ('manipulation_node', 'manipulation_node'),
                                            ('gripper_sim', 'gripper_sim')])
def test_installed_executable_starts_and_stops_on_sigint(installed, ros, exe, node_name):
    prefix = installed / PACKAGE
    config = prefix / 'share' / PACKAGE / 'config' / 'softfinger.yaml'
    name = f'{node_name}_{os.getpid()}'
    proc = subprocess.Popen([str(prefix / 'lib' / PACKAGE / exe), '--ros-args', '--params-file',
                             str(config), '-r', f'__node:={name}'],
                            env=_env(prefix), cwd=installed, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        probe = ros.node('probe')
        up = ros.spin_until(lambda: name in probe.get_node_names() or proc.poll() is not None,
                            timeout=PROCESS_TIMEOUT)
        assert proc.poll() is None, proc.communicate()
        assert up, f'{name} not in the graph after {PROCESS_TIMEOUT} s'
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=PROCESS_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err


LAUNCH_SCRIPT = """
import sys
import launch
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
path, *pairs = sys.argv[1:]
include = IncludeLaunchDescription(PythonLaunchDescriptionSource(path),
                                   launch_arguments=[tuple(p.split(':=', 1)) for p in pairs])
service = launch.LaunchService(argv=[])
service.include_launch_description(launch.LaunchDescription([include]))
sys.exit(service.run())
"""


def _installed_elsewhere(env: dict, package: str) -> bool:
    """Return whether the ament index of ``env`` has ``package`` (robot_state_publisher)."""
    found = subprocess.run([sys.executable, '-c', 'import sys; from ament_index_python import '
                            'packages as p; sys.exit(sys.argv[1] not in p.get_packages_with_'
                            'prefixes())', package], env=env, capture_output=True, timeout=60)
    return found.returncode == 0


def test_launch_file_starts_the_chosen_nodes_in_a_namespace(installed, ros, tmp_path):
    """
    The installed launch file, run by the real launch/launch_ros (skipped without them).

    ``use_sim_time:=true`` reaches every node; ``robot_description:=true`` starts
    robot_state_publisher with the installed URDF where it is installed and says so where not.
    """
    pytest.importorskip('launch_ros')     # ``launch`` alone would find the repository's launch/
    from rclpy.parameter_client import AsyncParameterClient

    prefix = installed / PACKAGE
    launch_file = prefix / 'share' / PACKAGE / 'launch' / 'softfinger.launch.py'
    assert launch_file.is_file()
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    object_width: 0.031\n'
                      '    finger_spacing: 0.071\n')
    namespace = f'/launched_{os.getpid()}'
    joints = f'/remapped_joint_states_{os.getpid()}'
    env = _env(prefix)
    publisher = _installed_elsewhere(env, 'robot_state_publisher')
    proc = subprocess.Popen([sys.executable, '-c', LAUNCH_SCRIPT, str(launch_file),
                             f'namespace:={namespace}', f'params_file:={params}',
                             f'joint_states:={joints}', 'sim:=true', 'manipulation:=false',
                             'use_sim_time:=true', 'robot_description:=true'],
                            env=env, cwd=installed, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        probe = ros.node('launch_probe')
        started = ('solver_node', 'stability_node', 'gripper_sim')
        wanted = {f'{namespace}/{n}' for n in started + (
            ('robot_state_publisher',) if publisher else ())}

        def names():
            return {f"{ns.rstrip('/')}/{n}" for n, ns in probe.get_node_names_and_namespaces()}

        def publishers():
            return {f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                    for i in probe.get_publishers_info_by_topic(joints)}
        up = ros.spin_until(lambda: (wanted <= names() and f'{namespace}/gripper_sim'
                                     in publishers()) or proc.poll() is not None, timeout=60.0)
        assert up and proc.poll() is None, proc.communicate(timeout=5)[0][-3000:]
        assert f'{namespace}/manipulation_node' not in names()
        client = AsyncParameterClient(probe, f'{namespace}/solver_node')
        assert client.wait_for_services(timeout_sec=30.0)
        future = client.get_parameters(['object_width', 'finger_spacing'])
        assert ros.spin_until(future.done, timeout=30.0)
        assert [v.double_value for v in future.result().values] == [0.031, 0.071]
        for node_name in started:           # use_sim_time reached every node
            client = AsyncParameterClient(probe, f'{namespace}/{node_name}')
            assert client.wait_for_services(timeout_sec=30.0), node_name
            future = client.get_parameters(['use_sim_time'])
            assert ros.spin_until(future.done, timeout=30.0)
            assert [v.bool_value for v in future.result().values] == [True], node_name
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, out[-3000:]
    assert 'Traceback' not in out, out[-3000:]
    if not publisher:
        assert ('robot_description:=true: robot_state_publisher is not installed' in out
                and 'share/softfinger_ros/urdf/softfinger_gripper.urdf' in out), out[-3000:]


def test_installed_manipulation_node_serves_the_action_with_the_installed_interfaces(
        installed, ros):
    from action_msgs.msg import GoalStatus
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.action import ActionClient
    from softfinger_msgs.action import Manipulate

    msgs = installed / MSGS
    assert (msgs / 'share' / MSGS / 'action' / 'Manipulate.action').is_file()
    prefix = installed / PACKAGE
    env = _env(prefix)
    where = subprocess.run([sys.executable, '-c', 'import softfinger_msgs; '
                            'print(softfinger_msgs.__file__)'], env=env, capture_output=True,
                           text=True, timeout=60)
    assert Path(where.stdout.strip()).is_relative_to(msgs), where.stdout + where.stderr
    namespace = f'/built_{os.getpid()}'
    procs = [subprocess.Popen([str(prefix / 'lib' / PACKAGE / exe), '--ros-args', '-r',
                               f'__ns:={namespace}'], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
             for exe in ('gripper_sim', 'manipulation_node')]
    try:
        probe = ros.node('build_probe')
        client = ActionClient(probe, Manipulate, f'{namespace}/manipulate')
        recent = []     # the node's own word that the driver's joint states reach it

        def on_diagnostics(msg):
            for status in msg.status:
                age = {kv.key: kv.value for kv in status.values}.get('joint state age [s]')
                if status.name == f'{namespace[1:]}/manipulation_node: manipulation' \
                        and float(age) <= 0.5:          # joint_state_timeout: goals accepted
                    recent.append(float(age))
        probe.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
        assert client.wait_for_server(timeout_sec=PROCESS_TIMEOUT)
        for _ in range(10):     # a goal each time the node reports recent joint states
            seen = len(recent)
            assert ros.spin_until(lambda: len(recent) > seen, timeout=PROCESS_TIMEOUT)
            sent = client.send_goal_async(Manipulate.Goal(yaw=math.nan, normal_force=20.0))
            assert ros.spin_until(sent.done, timeout=PROCESS_TIMEOUT)
            if sent.result().accepted:
                break
        assert sent.result().accepted
        result = sent.result().get_result_async()
        assert ros.spin_until(result.done, timeout=60.0)
        assert result.result().status == GoalStatus.STATUS_SUCCEEDED
        assert result.result().result.normal_force == pytest.approx(20.0, rel=1e-6)
        client.destroy()
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        outputs = [proc.communicate(timeout=30)[1] for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0], outputs
