# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger design`` through its command: the issue's checks that can fail, and the Dask runs.

- along a young_modulus sweep, max_grasp_force and peak_joint_torque scale exactly with E
  (eq. 27 is E times the geometry) and equal hand-derived values (the tilt limit of the
  symmetric close; the joint torque at the end of phase 1);
- the default design's row equals the stability library and the planner called directly;
- an object_width sweep reproduces the no-contact boundary 2a + W_obj <= W_fi;
- a design that cannot grasp is a row with a reason; bad arguments are one line, exit 2, and
  nothing is started;
- a distributed.LocalCluster with 2 workers, and 2 local workers, give the serial CSV bit for
  bit; Ctrl-C keeps the finished designs and --resume completes the same CSV, evaluating each
  design once;
- peak_joint_torque is the largest |tau| also where the joints pull (tau < 0), against eq. 27
  by finite differences with the object held.
"""
import csv
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.optimize import brentq
from softfinger_ros.core.design_rating import Design, evaluate_design, Task
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.gripper import QuasiStaticSolver, TwoFingerGripper
from softfinger_ros.core.joint_statics import joint_torques
from softfinger_ros.core.orientation_planner import OrientationPlanner
from softfinger_ros.core.paper_parameters import (DEFAULT_FINGER_SPACING, PAPER_FINGER_LENGTH,
                                                  PAPER_FINGERTIP_RADIUS, paper_gripper,
                                                  PAPER_YOUNG_MODULUS)
from softfinger_ros.core.stability.grasp import evaluate_grasp, StabilityParams
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.tools.design_plot import pareto_front


SOFTFINGER = str(Path(sys.executable).parent / 'softfinger')


def run(*args, timeout=300):
    return subprocess.run([SOFTFINGER, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def sweep(out, *args, check=True):
    result = run('design', *args, '--out', out)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def rows(out):
    with open(Path(out) / 'designs.csv', newline='') as stream:
        return list(csv.DictReader(stream))


# ---- E scaling and hand-derived values ----------------------------------------------------------
def symmetric_close_limit_force(young_modulus):
    """
    Return the largest normal force of the paper's gripper closing symmetrically, by hand.

    theta_obj = 0, d = L sin c on both fingertips (W_fi = 2a + W_obj), face tilt c; the close is
    valid while c <= atan((a - d) / sqrt(2 a d - d^2)) (docs/model.md, "Validity domain"), and
    F = pi E d^2 / cos^2 c (eq. 6's closed form).
    """
    a, length = PAPER_FINGERTIP_RADIUS, PAPER_FINGER_LENGTH

    def margin(c):
        d = length * math.sin(c)
        return math.atan((a - d) / math.sqrt(2 * a * d - d * d)) - c

    c = brentq(margin, 1e-3, math.asin(a / length) - 1e-9, xtol=1e-15)
    d = length * math.sin(c)
    return math.pi * young_modulus * d * d / math.cos(c) ** 2


def end_of_close_torque(young_modulus):
    """Return tau = F L cos phi + M at 8 deg, phi = -8 deg (docs/model.md, "Joint torques")."""
    length, c = PAPER_FINGER_LENGTH, math.radians(8.0)
    d = length * math.sin(c)
    force = math.pi * young_modulus * d * d / math.cos(c) ** 2
    moment = -2 * math.pi * young_modulus * d ** 3 * math.sin(-c) / (3 * math.cos(c) ** 3)
    return force * length * math.cos(c) + moment


@pytest.fixture(scope='module')
def modulus_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp('modulus')
    sweep(out, '--vary', 'young_modulus=log:1e4:1e8:5', '--workers', '1',
          '--metrics', 'max_grasp_force,peak_joint_torque')
    return rows(out)


def test_grasp_force_and_joint_torque_scale_exactly_with_young_modulus(modulus_sweep):
    assert len(modulus_sweep) == 5 and all(r['valid'] == 'true' for r in modulus_sweep)
    moduli = [float(r['young_modulus [Pa]']) for r in modulus_sweep]
    assert moduli[0] == 1e4 and moduli[-1] == 1e8
    force = [float(r['max_grasp_force [N]']) / e for r, e in zip(modulus_sweep, moduli)]
    torque = [float(r['peak_joint_torque [N m]']) / e for r, e in zip(modulus_sweep, moduli)]
    assert max(force) - min(force) <= 1e-13 * max(force)
    assert max(torque) - min(torque) <= 1e-13 * max(torque)
    # the tilt limit of the close by hand; the swing's peak torque is a little above the end of
    # the close's (the leading finger holds more while it turns)
    assert force[0] * 1e4 == pytest.approx(symmetric_close_limit_force(1e4), rel=1e-8)
    assert 1.0 < torque[0] / end_of_close_torque(1.0) < 1.01


# ---- the default design against the library -----------------------------------------------------
def test_default_design_row_equals_the_library_and_the_planner(tmp_path):
    sweep(tmp_path, '--vary', f'young_modulus={PAPER_YOUNG_MODULUS!r}:{PAPER_YOUNG_MODULUS!r}:1',
          '--workers', '1')
    (row,) = rows(tmp_path)
    gripper, params = paper_gripper(), StabilityParams()
    sequence = swing_sequence(rate_hz=10.0, swings=1)          # 2 deg steps at 20 deg/s
    solver = QuasiStaticSolver(gripper)
    states = [solver.solve(float(r), float(v))
              for r, v in zip(sequence.theta_r, sequence.theta_l)]
    start = max(i for i, phase in enumerate(sequence.phase) if phase == 1)
    rated = states[start:]                 # from the end of the close through the swing
    reports = [evaluate_grasp(gripper, s, params) for s in rated]
    # I_f at the key states: the largest force and both extremes of theta_obj
    key = [max(rated, key=lambda s: s.force_r), min(rated, key=lambda s: s.theta_obj),
           max(rated, key=lambda s: s.theta_obj)]
    force = max(s.force_r for s in rated)
    low, high = OrientationPlanner(gripper).reachable_orientations(0.0, 0.0, force)
    expected = {
        'reachable_orientation_range [rad]': high - low,
        'max_grasp_force [N]': symmetric_close_limit_force(PAPER_YOUNG_MODULUS),
        'min_rotational_stiffness [N m/rad]': min(s.rotational_stiffness for s in rated),
        'min_slip_margin [1]': min(r.slip_roll.slip_margin for r in reports),
        'min_roll_margin [1]': min(r.slip_roll.roll_margin for r in reports),
        'min_manipulability [1]': min(r.manipulability.index for r in reports),
        'min_generable_wrench [N]': min(evaluate_grasp(gripper, s, params).wrench.index
                                        for s in key),
        'peak_joint_torque [N m]': max(abs(t) for s in rated for t in joint_torques(gripper, s)),
    }
    assert row['valid'] == 'true' and row['reason'] == '' and row['rated_states'] == '31'
    for column, value in expected.items():
        tolerance = 1e-8 if column == 'max_grasp_force [N]' else 1e-12
        assert float(row[column]) == pytest.approx(value, rel=tolerance), column
    # the paper's numbers: +-2.57 deg at 49 N, 2.51 N m per joint, I_m 0.526-0.530
    assert math.degrees(float(row['reachable_orientation_range [rad]'])) == pytest.approx(
        5.14, abs=0.01)
    assert float(row['peak_joint_torque [N m]']) == pytest.approx(2.51, abs=0.01)
    assert 0.52 < float(row['min_manipulability [1]']) < 0.531
    # the key states hold the swing's smallest I_f
    assert float(row['min_generable_wrench [N]']) == min(r.wrench.index for r in reports)


# ---- issue 29 section 1: the peak torque is the largest |tau|, also where a joint pulls ------
def held_object_torques(gripper, state, step=1e-6):
    """
    Return (tau_r, tau_l) [N m] = dU/dtheta_i of eq. 27, the object held, by central differences.

    The object is held where the other fingertip and its face are: turning the right finger at
    fixed theta_obj and d_l moves the right fingertip against a fixed face (d_r = D - d_l), and
    the left one at fixed d_r likewise. Only the energy (eq. 6) and the geometry (eqs. 17-20).
    """
    def right(theta_r):
        d_r = gripper.total_displacement(state.theta_obj, theta_r, state.theta_l) - state.d_l
        return gripper.total_energy(d_r, state.theta_obj, theta_r, state.theta_l)

    def left(theta_l):
        return gripper.total_energy(state.d_r, state.theta_obj, state.theta_r, theta_l)

    return tuple((energy(theta + step) - energy(theta - step)) / (2 * step)
                 for energy, theta in ((right, state.theta_r), (left, state.theta_l)))


def test_peak_joint_torque_is_the_largest_magnitude_where_the_joints_pull():
    """
    Short fingers (L = 1 mm) opened past parallel on a wide object: both joints pull (tau < 0).

    tau_i = F (L cos phi - 2 d tan phi / 3) turns negative once the patch's tilt moment beats the
    lever arm (phi > 0 here, the fingers opening); the peak is then |tau| at the widest opening,
    not the largest signed torque (0.096 N m at parallel).
    """
    tip = HemisphericalFingertip(radius=0.05, young_modulus=PAPER_YOUNG_MODULUS)
    gripper = TwoFingerGripper(tip, finger_length=0.001, finger_spacing=0.12, object_width=0.04)
    path = tuple((math.radians(r), math.radians(v))
                 for r, v in ((0, 0), (-10, -10), (-20, -20), (-30, -30), (-40, -36)))
    result = evaluate_design(Design(gripper, StabilityParams()), Task('path', path=path),
                             ['peak_joint_torque'])
    assert result.valid and result.rated_states == 5, result.reason
    solver = QuasiStaticSolver(gripper)
    torques = [held_object_torques(gripper, solver.solve(r, v)) for r, v in path]
    assert torques[0][0] > 0.09 and torques[0][1] > 0.09                # parallel: they push
    assert all(t < -0.01 for pair in torques[2:] for t in pair)         # opened: they pull
    peak = max(abs(t) for pair in torques for t in pair)
    assert peak > 5 * max(t for pair in torques for t in pair)
    assert result.metrics['peak_joint_torque'] == pytest.approx(peak, rel=1e-7)


def test_grasp_task_rates_the_reachable_range_at_its_force(tmp_path):
    sweep(tmp_path, '--vary', 'young_modulus=304000.0:304000.0:1', '--task', 'grasp:30',
          '--workers', '1', '--metrics', 'reachable_orientation_range,peak_joint_torque')
    (row,) = rows(tmp_path)
    low, high = OrientationPlanner(paper_gripper()).reachable_orientations(0.0, 0.0, 30.0)
    assert row['valid'] == 'true'
    assert float(row['reachable_orientation_range [rad]']) == pytest.approx(high - low, abs=1e-5)
    assert math.degrees(high) == pytest.approx(2.35, abs=0.01)      # docs/model.md: +-2.35 deg


def test_bag_task_rates_the_recorded_path_in_contact(tmp_path):
    default = ['--vary', 'young_modulus=304000.0:304000.0:1', '--workers', '1']
    sweep(tmp_path / 'swing', *default)
    bag = Path(__file__).resolve().parents[1] / 'bags' / 'swing_sequence.mcap'
    sweep(tmp_path / 'bag', *default, '--task', f'bag:{bag}')
    (swing,), (path,) = rows(tmp_path / 'swing'), rows(tmp_path / 'bag')
    assert path['valid'] == 'true' and int(path['rated_states']) > 100     # three swings
    # the same swing extremes, so the same I_f; the path also rates the close from first touch
    assert float(path['min_generable_wrench [N]']) == pytest.approx(
        float(swing['min_generable_wrench [N]']), rel=1e-9)
    assert float(path['min_rotational_stiffness [N m/rad]']) < 0.01 * float(
        swing['min_rotational_stiffness [N m/rad]'])
    assert float(path['peak_joint_torque [N m]']) == pytest.approx(
        float(swing['peak_joint_torque [N m]']), rel=1e-3)


# ---- the no-contact boundary and designs that cannot grasp --------------------------------------
@pytest.mark.parametrize('grid', ['0.005:0.04:36', '0.03:0.0300001:2'])
def test_object_width_sweep_reproduces_the_no_contact_boundary(tmp_path, grid):
    sweep(tmp_path, '--vary', f'object_width={grid}', '--workers', '1',
          '--metrics', 'peak_joint_torque')
    table = rows(tmp_path)
    widths = [float(r['object_width [m]']) for r in table]
    clear = [r['clear_when_open'] == 'true' for r in table]
    assert clear == [2.0 * PAPER_FINGERTIP_RADIUS + w <= DEFAULT_FINGER_SPACING for w in widths]
    assert True in clear and False in clear


def test_a_design_that_cannot_grasp_is_a_row_with_a_reason(tmp_path):
    sweep(tmp_path, '--vary', 'object_width=0.005:0.045:3', '--workers', '1')
    narrow, middle, wide = rows(tmp_path)
    assert narrow['valid'] == 'false' and narrow['reason'].startswith('no contact:')
    assert math.isnan(float(narrow['min_generable_wrench [N]']))
    assert middle['valid'] == 'true' and float(middle['min_generable_wrench [N]']) > 0
    assert wide['valid'] == 'false' and wide['reason'].startswith('out_of_domain at')
    sweep(tmp_path / 'force', '--vary', 'young_modulus=304000.0:304000.0:1', '--task',
          'grasp:5000', '--workers', '1')
    (row,) = rows(tmp_path / 'force')
    assert row['valid'] == 'false' and 'the planner cannot grasp at 5000 N' in row['reason']
    assert "leaves the model's validity domain" in row['reason']


@pytest.mark.parametrize('args, message', [
    (['--vary', 'young_modulus=1e6:1e5:3'], 'LO > HI'),
    (['--vary', 'young_modulus=1e5:1e6:0'], 'N must be >= 1'),
    (['--vary', 'youngs_modulus=1e5:1e6:3'], "unknown parameter 'youngs_modulus'"),
    (['--vary', 'young_modulus=10:1e6:3'], "outside the parameter's range [100, 1e+11] Pa"),
    (['--vary', 'moment_segments=2:20:3'], "outside the parameter's range [2, 16] segments"),
    (['--vary', 'fingertip_radius=log:0:0.02:3'], 'a log range needs LO > 0'),
    (['--vary', 'object_width=0.02:0.04'], 'expected object_width=[log:]LO:HI:N'),
    (['--vary', 'object_width=0.02:0.04:3', '--sample', '4'], 'with --sample'),
    (['--vary', 'object_width=0.02:0.04:3', '--task', 'grasp:-1'], 'finite force > 0 N'),
    (['--vary', 'object_width=0.02:0.04:3', '--metrics', 'grip'], "unknown metric 'grip'"),
    (['--vary', 'object_width=0.02:0.04:3', '--workers', '0'], '--workers must be >= 1'),
])
def test_an_invalid_argument_is_one_line_and_exit_2_before_any_work(tmp_path, args, message):
    out = tmp_path / 'never'
    result = run('design', *args, '--out', out)
    assert result.returncode == 2
    assert result.stderr.startswith('softfinger design: error: ')
    assert result.stderr.count('\n') == 1 and message in result.stderr, result.stderr
    assert result.stdout == '' and not out.exists()


# ---- Dask: the same rows bit for bit; Ctrl-C and --resume ---------------------------------------
GRID = ['--vary', 'young_modulus=log:1e5:1e6:2', '--vary', 'roughness_shear_product=log:1e5:1e6:3']


def test_local_cluster_and_local_workers_give_the_serial_rows_bit_for_bit(tmp_path):
    from distributed import LocalCluster
    sweep(tmp_path / 'serial', *GRID, '--workers', '1')
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address='127.0.0.1:0') as cluster:
        result = sweep(tmp_path / 'cluster', *GRID, '--scheduler', cluster.scheduler_address,
                       '--batch', '2')
    assert 'on 2 worker(s)' in result.stdout
    sweep(tmp_path / 'local', *GRID, '--workers', '2', '--batch', '1')
    serial = (tmp_path / 'serial' / 'designs.csv').read_bytes()
    assert len(rows(tmp_path / 'serial')) == 6
    assert (tmp_path / 'cluster' / 'designs.csv').read_bytes() == serial
    assert (tmp_path / 'local' / 'designs.csv').read_bytes() == serial
    # the plots of that sweep
    heat = run('design-plot', tmp_path / 'serial', '--x', 'young_modulus', '--y',
               'roughness_shear_product', '--metric', 'min_generable_wrench')
    assert heat.returncode == 0, heat.stderr
    assert (tmp_path / 'serial' / 'heatmap_min_generable_wrench.png').stat().st_size > 1000
    front = run('design-plot', tmp_path / 'serial', '--pareto', 'min_generable_wrench',
                'peak_joint_torque')
    assert front.returncode == 0 and 'Pareto front of' in front.stdout, front.stderr


def _worker_state():
    import os
    import sys
    import dask
    return {'profile': dask.config.get('distributed.worker.profile.enabled'),
            'tick': dask.config.get('distributed.admin.tick.interval'),
            'malloc_trim_threshold': os.environ.get('MALLOC_TRIM_THRESHOLD_'),
            'imported': 'softfinger_ros.core.design_rating' in sys.modules}


READY_WORKER = {'profile': False, 'tick': '1s', 'malloc_trim_threshold': None, 'imported': True}


def test_local_workers_are_ready_and_run_with_the_worker_config(monkeypatch):
    """
    Profiler off, glibc's own trimming, a 1 s tick, the evaluation imported.

    Each of the first three took compute from the designs on 2 workers (docs/benchmarks.md).
    A nanny leaks its MALLOC_TRIM_THRESHOLD_ into this process (an earlier test's cluster).
    """
    from softfinger_ros.tools.design import _client
    monkeypatch.delenv('MALLOC_TRIM_THRESHOLD_', raising=False)
    client, cluster = _client(2, None)
    try:
        assert list(client.run(_worker_state).values()) == [READY_WORKER] * 2
    finally:
        client.close()
        cluster.close()


def test_docs_dask_worker_config_is_the_commands_and_gives_the_serial_rows(tmp_path, monkeypatch):
    """docs/design.md's scheduler and `DASK_CONFIG=config/dask dask worker`, on loopback."""
    import dask
    from distributed import Client
    from softfinger_ros.tools.design import LOCAL_WORKER_CONFIG
    folder = Path(__file__).resolve().parents[1] / 'config' / 'dask'
    shipped = dask.config.collect(paths=[str(folder)], env={})
    for key, value in LOCAL_WORKER_CONFIG.items():
        assert dask.config.get(key, config=shipped) == value, key
    monkeypatch.delenv('MALLOC_TRIM_THRESHOLD_', raising=False)
    dask_cli = str(Path(sys.executable).parent / 'dask')
    address_file = tmp_path / 'scheduler.json'
    env = {**os.environ, 'DASK_CONFIG': str(folder),       # and _worker_state's module
           'PYTHONPATH': os.pathsep.join(filter(None, [str(Path(__file__).parent),
                                                       os.environ.get('PYTHONPATH')]))}
    scheduler = subprocess.Popen([dask_cli, 'scheduler', '--host', '127.0.0.1', '--port', '0',
                                  '--no-dashboard', '--scheduler-file', str(address_file)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers = None
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            assert scheduler.poll() is None, scheduler.communicate()
            time.sleep(0.05)
        workers = subprocess.Popen([dask_cli, 'worker', '--scheduler-file', str(address_file),
                                    '--nworkers', '2', '--nthreads', '1', '--no-dashboard'],
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        with Client(scheduler_file=str(address_file), timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)
            address = client.scheduler.address
            states = [{**state, 'imported': True} for state in client.run(_worker_state).values()]
            assert states == [READY_WORKER] * 2        # (this module imports the evaluation)
        sweep(tmp_path / 'serial', *GRID, '--workers', '1')
        result = sweep(tmp_path / 'cluster', *GRID, '--scheduler', address, '--batch', '2')
        assert 'on 2 worker(s)' in result.stdout
        assert ((tmp_path / 'cluster' / 'designs.csv').read_bytes()
                == (tmp_path / 'serial' / 'designs.csv').read_bytes())
    finally:
        for process in (workers, scheduler):
            if process is not None and process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in (workers, scheduler):
            if process is not None:
                try:
                    process.communicate(timeout=60)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.communicate()


def test_ctrl_c_keeps_finished_designs_and_resume_completes_the_same_csv(tmp_path):
    args = ['--vary', 'object_mass=0.0:1.0:60', '--metrics', 'min_generable_wrench',
            '--workers', '1']
    sweep(tmp_path / 'whole', *args)
    whole = (tmp_path / 'whole' / 'designs.csv').read_text()
    out = tmp_path / 'cut'
    process = subprocess.Popen([SOFTFINGER, 'design', *args, '--out', str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and process.poll() is None:
            path = out / 'designs.csv'
            if path.exists() and path.read_text().count('\n') >= 4:    # header + 3 rows
                break
            time.sleep(0.02)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, err
    assert 'interrupted:' in err and '--resume continues' in err
    kept = (out / 'designs.csv').read_text().splitlines()
    assert 4 <= len(kept) < 61
    assert set(kept) <= set(whole.splitlines())          # finished rows, complete and correct
    refused = run('design', *args, '--out', out)
    assert refused.returncode == 2 and 'exists: --resume continues it' in refused.stderr
    resumed = sweep(out, *args, '--resume')
    assert (out / 'designs.csv').read_text() == whole
    # each design evaluated once: the resumed run starts after the kept rows
    assert progress_counts(resumed.stderr, 60)[0] == len(kept), resumed.stderr


def test_pareto_front_by_hand():
    points = np.array([[1.0, 5.0], [2.0, 4.0], [1.5, 3.0], [3.0, 1.0], [0.5, 0.5]])
    assert sorted(pareto_front(points, (False, False))) == [0, 1, 3]
    # the second metric lower-is-better (a torque): small torque and large first metric win
    assert sorted(pareto_front(points, (False, True))) == [3, 4]


# ---- issue 25 section 5: a binary or foreign designs.csv is exit 2 with the file's name -----
@pytest.fixture(scope='module')
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp('small') / 'sweep'
    sweep(out, '--vary', 'young_modulus=2e5:3e5:2', '--workers', '1')
    return out


FOREIGN = {
    'binary': b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe',
    'latin-1 text': 'design,valid\n0,Ja\xe9\n'.encode('latin-1'),
    'NUL bytes': b'design,valid\n0,\x00\x00\n',
    'another CSV': b'name,age\nada,36\n',
}


@pytest.mark.parametrize('content', list(FOREIGN))
@pytest.mark.parametrize('command', ['design --resume', 'design-plot'])
def test_a_binary_or_foreign_designs_csv_is_exit_2_with_its_name(tmp_path, small_sweep,
                                                                 content, command):
    out = tmp_path / 'sweep'
    out.mkdir()
    for name in ('designs.csv', 'sweep.json'):
        (out / name).write_bytes((small_sweep / name).read_bytes())
    csv_path = out / 'designs.csv'
    csv_path.write_bytes(FOREIGN[content])
    if command == 'design-plot':
        done = run('design-plot', out, '--pareto', 'max_grasp_force', 'peak_joint_torque')
        prefix = 'softfinger: error: '
    else:
        done = run('design', '--vary', 'young_modulus=2e5:3e5:2', '--workers', '1', '--out',
                   out, '--resume')
        prefix = 'softfinger design: error: '
    assert done.returncode == 2, done.stderr
    assert done.stderr.count('\n') == 1 and done.stderr.startswith(f'{prefix}{csv_path}: ')
    assert 'Traceback' not in done.stderr and 'codec' not in done.stderr
    assert csv_path.read_bytes() == FOREIGN[content]     # left as it was
    assert sorted(p.name for p in out.iterdir()) == ['designs.csv', 'sweep.json']


# ---- issue 29 section 3: --resume neither trusts a cut last row nor redoes a finished one ----
WIDTHS = ['--vary', 'object_width=0.005:0.04:6', '--metrics', 'min_generable_wrench',
          '--workers', '1']


@pytest.fixture(scope='module')
def width_sweep(tmp_path_factory):
    """Return the whole CSV and sweep.json of WIDTHS (designs 0 and 1 cannot grasp)."""
    whole = tmp_path_factory.mktemp('widths')
    sweep(whole, *WIDTHS)
    return (whole / 'designs.csv').read_text(), (whole / 'sweep.json').read_text()


def resumed_from(out, width_sweep, csv_text):
    """Resume WIDTHS in ``out`` from ``csv_text``; return the run (the CSV must be the whole)."""
    out.mkdir()
    (out / 'sweep.json').write_text(width_sweep[1])
    (out / 'designs.csv').write_text(csv_text)
    resumed = sweep(out, *WIDTHS, '--resume')
    assert (out / 'designs.csv').read_text() == width_sweep[0]
    return resumed


def progress_counts(stderr, total):
    """Return the designs done of each progress line (the first one follows the first design)."""
    return [int(done) for done in re.findall(rf'\] (\d+)/{total} designs', stderr)]


def test_resume_redoes_a_cut_last_row_and_no_finished_design(tmp_path, width_sweep):
    lines = width_sweep[0].splitlines()
    assert len(lines) == 7 and lines[2].endswith('never touch the object along the task')
    # killed while writing row 1: all its cells there, the reason cut short, no line end
    resumed = resumed_from(tmp_path / 'cut', width_sweep,
                           '\n'.join(lines[:2]) + '\n' + lines[2][:-10])
    # row 0 kept, rows 1-5 computed (the cut one again, not the finished one): the line counts
    # the designs after the first, which is timed alone
    assert re.search(r'^4 designs on 1 worker\(s\)', resumed.stdout, re.M), resumed.stdout
    assert progress_counts(resumed.stderr, 6)[0] == 2, resumed.stderr


def test_resume_after_whole_rows_evaluates_each_missing_design_once(tmp_path, width_sweep):
    """As Ctrl-C leaves it (every row whole): rows 0-2 kept, exactly designs 3-5 evaluated."""
    lines = width_sweep[0].splitlines()
    resumed = resumed_from(tmp_path / 'whole_rows', width_sweep, '\n'.join(lines[:4]) + '\n')
    assert re.search(r'^2 designs on 1 worker\(s\)', resumed.stdout, re.M), resumed.stdout
    counts = progress_counts(resumed.stderr, 6)
    assert counts[0] == 4 and counts[-1] == 6, resumed.stderr
    # a whole sweep resumed evaluates nothing and leaves the CSV as it was
    done = resumed_from(tmp_path / 'all', width_sweep, width_sweep[0])
    assert 'designs on' not in done.stdout and progress_counts(done.stderr, 6) == []


def test_sample_spreads_a_log_range_evenly_over_its_decades(tmp_path):
    """--sample of log:1e4:1e8: a Latin hypercube in log space, 10 of 40 designs per decade."""
    sweep(tmp_path, '--vary', 'young_modulus=log:1e4:1e8', '--sample', '40', '--metrics',
          'min_generable_wrench', '--workers', '1')
    values = [float(row['young_modulus [Pa]']) for row in rows(tmp_path)]
    assert len(values) == 40 and all(1e4 <= v <= 1e8 for v in values)
    decades = sorted(math.floor(math.log10(v)) for v in values)
    assert decades == [4] * 10 + [5] * 10 + [6] * 10 + [7] * 10    # linear: 36 above 1e7
    # one value per stratum of log space: 40 strata of a tenth of a decade each
    assert sorted(int((math.log10(v) - 4) * 10) for v in values) == list(range(40))
