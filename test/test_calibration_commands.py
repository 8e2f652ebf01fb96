# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger fit`` and ``softfinger compare`` as a user runs them, on synthetic recordings.

The recordings come from "true" grippers that are not the defaults (E x 0.6, object width
-2 mm, joint offsets of +-1.5 deg, finger length, spacing and fingertip radius drawn at random)
with Gaussian noise, a few outliers and a 2 ms measurement delay. The fit must recover every
parameter the measurements determine within three standard errors and a stated tolerance, say
in one line which ones they do not determine, and write a params file that brings ``compare``
to the noise level and that every node's ``--params-file`` takes.
"""
import math
from pathlib import Path
import re
import subprocess
import sys

import numpy as np
import pytest
from softfinger_ros.core.calibration import CalibrationParameters
from softfinger_ros.core.paper_parameters import (DEFAULT_FINGER_SPACING, DEFAULT_OBJECT_WIDTH,
                                                  PAPER_FINGER_LENGTH, PAPER_FINGERTIP_RADIUS,
                                                  PAPER_YOUNG_MODULUS)
from softfinger_ros.logic.params_file import read_params_file
from softfinger_ros.tools.synthetic_recording import (NOISE, POSE_TOPIC, WRENCH_TOPICS,
                                                      write_synthetic_recording)


BIN = Path(sys.executable).parent
R = math.radians
SENSORS = ['--pose-topic', POSE_TOPIC, '--wrench-topics', ','.join(WRENCH_TOPICS), '--effort']
GEOMETRY = 'finger_length,finger_spacing,object_width,right_offset,left_offset'
# how close each estimate must come to the truth (besides three standard errors)
TOLERANCE = {'young_modulus': 0.01 * 0.6 * PAPER_YOUNG_MODULUS, 'finger_length': 1e-4,
             'finger_spacing': 2e-4, 'object_width': 2e-4, 'right_offset': R(0.1),
             'left_offset': R(0.1), 'right_effort_scale': 0.05, 'left_effort_scale': 0.05}


def _truth(seed: int, **values) -> CalibrationParameters:
    rng = np.random.default_rng(seed)
    return CalibrationParameters(
        young_modulus=0.6 * PAPER_YOUNG_MODULUS,
        fingertip_radius=PAPER_FINGERTIP_RADIUS + rng.uniform(-1e-3, 1e-3),
        finger_length=PAPER_FINGER_LENGTH + rng.uniform(-2e-3, 2e-3),
        finger_spacing=DEFAULT_FINGER_SPACING + rng.uniform(-1e-3, 1e-3),
        object_width=DEFAULT_OBJECT_WIDTH - 0.002, right_offset=R(1.5), left_offset=R(-1.5)
    ).with_values(values)


def softfinger(*args, timeout=240):
    return subprocess.run([str(BIN / 'softfinger'), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def estimates(stdout: str) -> dict[str, tuple[float, float]]:
    """Return name -> (estimate, standard error) from the fit's table."""
    rows = re.findall(r'^(\w+)\s+(\S+)\s+(\S+)\s+(\S+) (?:Pa|m|rad|effort units per N m)',
                      stdout, re.MULTILINE)
    return {name: (float(estimate), float(error)) for name, _, estimate, error in rows}


def _with_held_radius(truth: CalibrationParameters) -> CalibrationParameters:
    """Return the truth as a fit holding the radius at the default sees it: the same 2a + W_obj."""
    return truth.with_values({'fingertip_radius': PAPER_FINGERTIP_RADIUS,
                              'object_width': 2 * truth.fingertip_radius + truth.object_width
                              - 2 * PAPER_FINGERTIP_RADIUS})


def _check(found, truth, names):
    for name in names:
        estimate, error = found[name]
        true = truth.value(name)
        assert abs(estimate - true) < 3.0 * error, (name, estimate, true, error)
        assert abs(estimate - true) < TOLERANCE[name], (name, estimate, true)


@pytest.fixture(scope='module')
def full(tmp_path_factory):
    """Return a recording with poses, wrenches and efforts, and its fit."""
    tmp = tmp_path_factory.mktemp('full')
    truth = _truth(7)
    bag = tmp / 'recording.mcap'
    write_synthetic_recording(bag, truth, seed=11)
    fitted = tmp / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus,fingertip_radius,' + GEOMETRY,
                     *SENSORS, '--out', fitted, '--plot', tmp / 'plots')
    return truth, bag, fitted, run, tmp


def test_the_fit_recovers_every_identifiable_parameter(full):
    truth, _, fitted, run, tmp = full
    assert run.returncode == 0, run.stderr
    found = estimates(run.stdout)
    _check(found, _with_held_radius(truth), ['young_modulus', *GEOMETRY.split(',')])
    # a and W_obj enter only as 2a + W_obj: the radius is held, the sum is determined
    assert ('fingertip_radius and object_width are not separately identifiable: the model '
            'depends on 2a + W_obj only') in run.stdout
    assert 'fingertip_radius' not in found
    value, error = map(float, re.search(r'determined: 2 fingertip_radius \+ object_width = '
                                        r'(\S+) \+- (\S+) m', run.stdout).groups())
    span = 2 * truth.fingertip_radius + truth.object_width
    assert abs(value - span) < 3 * error and abs(value - span) < 2e-4
    assert re.search(r'softfinger fit: iteration \d+, cost', run.stderr)      # progress
    sections = dict(read_params_file(fitted))['/**']
    assert sections['young_modulus'] == pytest.approx(found['young_modulus'][0], rel=1e-5)
    assert sections['fingertip_radius'] == PAPER_FINGERTIP_RADIUS       # held at the start
    assert sections['pose_topic'] == POSE_TOPIC and sections['use_effort'] is True
    for name in ('measured_vs_predicted.png', 'residuals.png'):
        assert (tmp / 'plots' / name).stat().st_size > 20_000


def _compare_rows(stdout: str) -> dict[str, list[float]]:
    rows = {}
    for line in stdout.splitlines():
        match = re.match(r'\s+(orientation theta_obj|position [xy]|force \w+|effort \w+)\s+'
                         r'(\d+)\s+(.*?)\s+(deg|mm|N m|N)$', line)
        if match:
            rows[match.group(1)] = [float(match.group(2))] + [
                float(v) for v in match.group(3).split()]
    return rows


SHOWN_NOISE = {'orientation theta_obj': math.degrees(NOISE['orientation']),
               'position x': 1e3 * NOISE['position'], 'position y': 1e3 * NOISE['position'],
               'force right': NOISE['force'], 'force left': NOISE['force'],
               'effort right': NOISE['effort'], 'effort left': NOISE['effort']}


def test_the_written_params_bring_compare_to_the_noise_level(full):
    _, bag, fitted, _, tmp = full
    run = softfinger('compare', bag, '--params-file', fitted, '--plot', tmp / 'compared')
    assert run.returncode == 0, run.stderr
    rows = _compare_rows(run.stdout)
    assert set(rows) == set(SHOWN_NOISE)
    for name, noise in SHOWN_NOISE.items():
        count, rms, clean, largest, mean, estimated, outliers = rows[name]
        assert abs(clean - noise) < 0.1 * noise, (name, clean, noise)        # the noise level
        assert abs(mean) < 0.2 * noise, (name, mean)                         # no bias left
        assert outliers == 5 and rms > clean                     # the recording's outliers
        assert abs(estimated - noise) < 0.15 * noise, (name, estimated)
    defaults = _compare_rows(softfinger('compare', bag, *SENSORS).stdout)     # not fitted
    assert all(defaults[name][2] > 2 * noise for name, noise in SHOWN_NOISE.items())


def test_poses_alone_leave_young_modulus_unidentified(tmp_path):
    truth = _truth(8)
    bag = tmp_path / 'poses.mcap'
    write_synthetic_recording(bag, truth, seed=12, wrenches=False, effort=False)
    fitted = tmp_path / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus,' + GEOMETRY, '--pose-topic',
                     POSE_TOPIC, '--out', fitted)
    assert run.returncode == 0, run.stderr
    assert ('young_modulus is not identifiable from object poses alone: the equilibrium does '
            'not depend on E') in run.stdout
    found = estimates(run.stdout)
    assert 'young_modulus' not in found
    _check(found, _with_held_radius(truth), GEOMETRY.split(','))
    assert dict(read_params_file(fitted))['/**']['young_modulus'] == PAPER_YOUNG_MODULUS


def test_efforts_in_unknown_units_give_e_times_their_scale(tmp_path):
    truth = _truth(9, right_effort_scale=7.5, left_effort_scale=6.0)
    bag = tmp_path / 'current.mcap'
    write_synthetic_recording(bag, truth, seed=13, wrenches=False,
                              noise={'effort': 7.0 * NOISE['effort']})
    run = softfinger('fit', bag, '--fit',
                     'young_modulus,right_effort_scale,left_effort_scale,' + GEOMETRY,
                     '--pose-topic', POSE_TOPIC, '--effort')
    assert run.returncode == 0, run.stderr
    assert ('young_modulus, right_effort_scale and left_effort_scale are not separately '
            'identifiable from efforts in unknown units: only E x scale is') in run.stdout
    for side in ('right', 'left'):
        value, error = map(float, re.search(
            rf'determined: young_modulus x {side}_effort_scale = (\S+) \+- (\S+)',
            run.stdout).groups())
        product = truth.young_modulus * truth.value(f'{side}_effort_scale')
        assert abs(value - product) < 3 * error and abs(value - product) < 0.01 * product


def _no_outputs(tmp_path):
    return not (tmp_path / 'out.yaml').exists() and not (tmp_path / 'plots').exists()


@pytest.fixture(scope='module')
def plain(tmp_path_factory):
    bag = tmp_path_factory.mktemp('plain') / 'recording.mcap'
    write_synthetic_recording(bag, _truth(10), seed=14, swings=1)
    late = bag.with_name('late.mcap')
    # a camera whose clock runs 30 s ahead: no JointState near any of its stamps
    write_synthetic_recording(late, _truth(10), seed=14, swings=1, delay=30.0)
    return bag, late


@pytest.mark.parametrize('case, args, message', [
    ('no topics', ['--fit', 'object_width'], 'no measurement topics: give --pose-topic'),
    ('late stamps', ['--fit', 'object_width', '--pose-topic', POSE_TOPIC],
     f'{POSE_TOPIC}: no measurement matched: no JointState stamp within 5 ms of any of its'),
    ('not fittable', ['--fit', 'object_width,object_mass', '--effort'],
     "--fit: 'object_mass' is not fittable (fittable: young_modulus,"),
    ('no convergence', ['--fit', 'young_modulus,' + GEOMETRY, *SENSORS, '--max-evaluations',
                        '2'], 'the fit did not converge within 2 evaluations of the path: '),
    ('missing topic', ['--fit', 'object_width', '--pose-topic', '/mocap/pose'],
     'no topic /mocap/pose (the bag has /camera/object_pose, /joint_states'),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(plain, tmp_path, case, args, message):
    bag = plain[1] if case == 'late stamps' else plain[0]
    run = softfinger('fit', bag, *args, '--out', tmp_path / 'out.yaml', '--plot',
                     tmp_path / 'plots')
    assert run.returncode == 2, (run.stdout, run.stderr)
    error = run.stderr.strip().splitlines()[-1]
    assert error.startswith('softfinger: error: ') and message in error, error
    assert 'Traceback' not in run.stderr and run.stdout == ''
    assert _no_outputs(tmp_path)
    if case != 'not fittable' and case != 'no convergence':
        compared = softfinger('compare', bag, *args[2:], '--plot', tmp_path / 'plots')
        assert compared.returncode == 2 and compared.stderr.count('\n') == 1
        assert _no_outputs(tmp_path)


def test_every_node_starts_with_the_written_params(full, tmp_path, ros):
    """solver_node, stability_node, manipulation_node and gripper_sim take the fitted file."""
    import signal

    from sensor_msgs.msg import JointState
    from test_nodes_processes import Script

    _, _, fitted, _, _ = full
    params = dict(read_params_file(fitted))['/**']
    model = (f"E={params['young_modulus']:g} Pa, a={params['fingertip_radius']:g} m, "
             f"L={params['finger_length']:g} m, W_fi={params['finger_spacing']:g} m, "
             f"W_obj={params['object_width']:g} m")
    offset = f"theta_r = +1 * ('right_finger_joint' - {params['right_offset']:g})"
    scripts = {node: Script(tmp_path, node, '--ros-args', '--params-file', fitted, '-r',
                            f'__ns:=/fitted_{node}')
               for node in ('solver_node', 'stability_node', 'manipulation_node', 'gripper_sim')}
    seen = []
    ros.node('probe').create_subscription(JointState, '/fitted_gripper_sim/joint_states',
                                          seen.append, 10)
    try:
        for node in ('solver_node', 'stability_node', 'manipulation_node'):
            scripts[node].wait_for('subscribes ')
            line = next(t for t in scripts[node].text().splitlines() if 'subscribes ' in t)
            assert model in line and offset in line, line
        assert '/camera/object_pose, /right_sensor/wrench' in scripts['stability_node'].text()
        assert ros.spin_until(lambda: len(seen) >= 3, timeout=60.0)    # the stand-in driver
        assert seen[-1].name == ['right_finger_joint', 'left_finger_joint']
    finally:
        codes = {node: script.stop(signal.SIGINT) for node, script in scripts.items()}
    assert codes == dict.fromkeys(scripts, 0), {n: s.text()[-500:] for n, s in scripts.items()}


def _last_residual_status(path):
    from softfinger_ros.io import cdr
    from softfinger_ros.io.bag_reader import BagReader
    with BagReader(path) as reader:
        arrays = [cdr.decode_diagnostic_array(m.data) for m in reader.messages({'/diagnostics'})]
    return [s for s in arrays[-1].status if s.name == 'stability_node: model residual'][0]


def test_process_reports_the_model_residual_of_the_bags_measurements(full, tmp_path):
    """Offline, the stability node's status on bag time: fitted OK, the defaults ERROR."""
    _, bag, fitted, _, _ = full
    run = softfinger('process', bag, tmp_path / 'fitted.mcap', '--params-file', fitted)
    assert run.returncode == 0, run.stderr
    status = _last_residual_status(tmp_path / 'fitted.mcap')
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == 0, status.message
    assert float(values['orientation error RMS [deg]']) < 3 * math.degrees(NOISE['orientation'])
    assert float(values['force error RMS [N]']) < 3 * NOISE['force']
    assert int(values['right wrench matched']) > 1000 and values['pose unmatched'] == '0'
    sensors = tmp_path / 'sensors.yaml'
    sensors.write_text(f"/**:\n  ros__parameters:\n    pose_topic: '{POSE_TOPIC}'\n"
                       f"    right_wrench_topic: '{WRENCH_TOPICS[0]}'\n    use_effort: true\n")
    assert softfinger('process', bag, tmp_path / 'defaults.mcap', '--params-file',
                      sensors).returncode == 0
    status = _last_residual_status(tmp_path / 'defaults.mcap')
    assert status.level == 2 and 'force error' in status.message        # E x 0.6 unfitted


def _residual_statuses(path):
    from softfinger_ros.io import cdr
    from softfinger_ros.io.bag_reader import BagReader
    with BagReader(path) as reader:
        arrays = [cdr.decode_diagnostic_array(m.data) for m in reader.messages({'/diagnostics'})]
    return [s for a in arrays for s in a.status if s.name == 'stability_node: model residual']


def test_the_written_residual_limits_sit_above_the_noise_so_the_fitted_model_reads_ok(tmp_path):
    """Issue 25 section 3: 2 % effort noise on a 2.6 N m gripper: the right model reads OK."""
    truth = _truth(10)
    effort_noise = 0.05
    bag = tmp_path / 'noisy.mcap'
    write_synthetic_recording(bag, truth, seed=21, swings=3, noise={'effort': effort_noise})
    fitted = tmp_path / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus,' + GEOMETRY, *SENSORS, '--out', fitted)
    assert run.returncode == 0, run.stderr
    params = dict(read_params_file(fitted))['/**']
    # 4 and 8 times the noise RMS of what the live status compares (the centre's distance:
    # sqrt 2 times the per-axis noise), from the recording's known noise and its five
    # 30-sigma outliers per channel
    matched = {kind: int(re.search(rf'{kind} \(.*?\): \d+ measurements, (\d+) matched',
                                   run.stdout).group(1)) for kind in ('pose', 'right wrench',
                                                                      'effort')}
    spoiled = {kind: math.sqrt(1 + 5 * 30.0 ** 2 / n) for kind, n in matched.items()}
    expected = {'orientation': NOISE['orientation'] * spoiled['pose'],
                'position': math.sqrt(2) * NOISE['position'] * spoiled['pose'],
                'force': NOISE['force'] * spoiled['right wrench'],
                'torque': effort_noise * spoiled['effort']}
    for name, noise in expected.items():
        assert params[f'residual_warn_{name}'] == pytest.approx(4 * noise, rel=0.15), name
        assert params[f'residual_error_{name}'] == pytest.approx(
            2 * params[f'residual_warn_{name}'], rel=0.01), name
    assert ('model residual limits WARN / ERROR (4 / 8 x the fitted residual RMS, outliers '
            'included): ') in run.stdout
    assert f"torque {params['residual_warn_torque']:.3g} / " in run.stdout
    # offline on bag time, as stability_node: every report with data is OK
    assert softfinger('process', bag, tmp_path / 'fitted.mcap', '--params-file',
                      fitted).returncode == 0
    statuses = _residual_statuses(tmp_path / 'fitted.mcap')
    with_data = [s for s in statuses if 'RMS' in s.message]
    assert len(with_data) >= 9, [s.message for s in statuses]     # 1 Hz of bag time
    assert all(s.level == 0 for s in with_data), [s.message for s in with_data if s.level]
    # the default limits (0.05 N m) are the noise: the same model without the written limits
    plain = tmp_path / 'plain.yaml'
    plain.write_text(''.join(line for line in fitted.read_text().splitlines(keepends=True)
                             if 'residual_' not in line))
    assert softfinger('process', bag, tmp_path / 'plain.mcap', '--params-file',
                      plain).returncode == 0
    levels = [s.level for s in _residual_statuses(tmp_path / 'plain.mcap') if 'RMS' in s.message]
    assert sum(level != 0 for level in levels) >= 3, levels
    # the same limits still catch a model that is wrong: E 10 % off
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text(re.sub(r'(young_modulus: )(\S+)',
                            lambda m: m.group(1) + repr(1.1 * float(m.group(2))),
                            fitted.read_text()))
    assert softfinger('process', bag, tmp_path / 'wrong.mcap', '--params-file',
                      wrong).returncode == 0
    levels = [s.level for s in _residual_statuses(tmp_path / 'wrong.mcap') if 'RMS' in s.message]
    assert levels.count(2) >= 5, levels


@pytest.mark.parametrize('args, message', [
    (['--fit', 'object_width', '--max-evaluations', '0'],
     '--max-evaluations 0: must be at least 1 (the number of re-trackings of the path'),
    (['--fit', 'object_width', '--max-evaluations', '-3'], '--max-evaluations -3: must be at'),
    (['--fit', ''], "--fit '': no parameter named (fittable: young_modulus,"),
    (['--fit', 'object_width,,finger_length'],
     "--fit 'object_width,,finger_length': an empty name between commas"),
    (['--fit', 'object_width,finger_length,object_width'],
     '--fit: object_width named more than once'),
    (['--fit', 'object_width', '--out', '{tmp}/missing/fitted.yaml'],
     '--out {tmp}/missing/fitted.yaml: no directory {tmp}/missing'),
    (['--fit', 'object_width', '--out', '{tmp}'],
     '--out {tmp}: not a regular file (a directory): refusing to write it'),
    (['--fit', 'object_width', '--plot', '{tmp}/file'],
     '--plot {tmp}/file: exists and is not a directory'),
    (['--fit', 'object_width', '--plot', '{tmp}/file/plots'],
     '--plot {tmp}/file/plots: {tmp}/file is not a directory'),
])
def test_fit_checks_its_options_before_reading_the_bag(tmp_path, args, message):
    """Issue 25 section 5: the option's own words, before the bag (here not an MCAP) is read."""
    bag = tmp_path / 'recording.mcap'
    bag.write_bytes(b'not a bag at all' * 100)
    (tmp_path / 'file').write_text('a regular file\n')
    args = [a.format(tmp=tmp_path) for a in args]
    run = softfinger('fit', bag, *args, '--effort')
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert run.stderr.count('\n') == 1 and run.stdout == '', run.stderr
    assert run.stderr.startswith('softfinger: error: ' + message.format(tmp=tmp_path)), run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ['file', 'recording.mcap']
    if '--plot' in args:
        compared = softfinger('compare', bag, *args[2:], '--effort')
        assert compared.returncode == 2 and compared.stderr.startswith(
            'softfinger: error: ' + message.format(tmp=tmp_path)), compared.stderr


@pytest.fixture(scope='module')
def swing(tmp_path_factory):
    """Return one swing of the worked example's gripper, with poses and efforts."""
    from softfinger_ros.tools.synthetic_recording import DEMO_TRUTH
    bag = tmp_path_factory.mktemp('swing') / 'swing.mcap'
    write_synthetic_recording(bag, DEMO_TRUTH, seed=5, swings=1, wrenches=False)
    return DEMO_TRUTH, bag


def test_samples_without_a_grasp_at_a_far_start_come_back_in_as_the_estimate_moves(swing,
                                                                                   tmp_path):
    """Issue 26 section 2: from E = 1000 Pa and L = 0.2 m, 315 of 334 poses had no grasp."""
    truth, bag = swing
    start = tmp_path / 'far.yaml'
    start.write_text('/**:\n  ros__parameters:\n    young_modulus: 1000.0\n'
                     '    finger_length: 0.2\n')
    run = softfinger('fit', bag, '--fit', 'young_modulus,' + GEOMETRY, '--pose-topic',
                     POSE_TOPIC, '--effort', '--params-file', start, '--out',
                     tmp_path / 'fitted.yaml')
    assert run.returncode == 0, run.stderr
    assert 'left out' not in run.stdout, run.stdout
    _check(estimates(run.stdout), truth, ['young_modulus', *GEOMETRY.split(',')])


def _one_configuration(tmp_path, n=300):
    """Return a recording whose every sample is at one joint configuration (8 deg, 8 deg)."""
    from softfinger_ros.tools.synthetic_recording import DEMO_TRUTH
    bag = tmp_path / 'one.mcap'
    write_synthetic_recording(bag, DEMO_TRUTH, seed=3, wrenches=False,
                              angles=(np.full(n, R(8.0)), np.full(n, R(8.0))))
    return bag


def test_a_recording_at_one_joint_configuration_never_writes_young_modulus_as_fitted(tmp_path):
    """Issue 26 section 1: judged at the estimate, reported, and no params file."""
    bag = _one_configuration(tmp_path)
    fitted = tmp_path / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus,object_width,right_offset,left_offset',
                     '--pose-topic', POSE_TOPIC, '--effort', '--max-evaluations', '1000',
                     '--out', fitted)
    assert re.search(r'young_modulus(, \w+)* and \w+ are not separately identifiable from this '
                     r'recording: it holds one joint configuration; young_modulus is held at '
                     r'304000 Pa', run.stdout), run.stdout
    assert 'young_modulus' not in estimates(run.stdout)
    # what is left does not explain the recording (held at a wrong start): refused
    assert run.returncode == 2 and not fitted.exists(), run.stderr
    assert 'the model does not explain the recording: ' in run.stderr


@pytest.fixture(scope='module')
def wide(tmp_path_factory):
    """Return a 41 mm object's recording (efforts only) and a start 14 mm too narrow."""
    from softfinger_ros.tools.synthetic_recording import DEMO_TRUTH
    tmp = tmp_path_factory.mktemp('wide')
    truth = DEMO_TRUTH.with_values({'object_width': 0.041, 'finger_spacing': 0.083})
    bag = tmp / 'wide.mcap'
    write_synthetic_recording(bag, truth, seed=8, swings=1, pose=False, wrenches=False)
    start = tmp / 'narrow.yaml'
    start.write_text('/**:\n  ros__parameters:\n    object_width: 0.027\n'
                     '    finger_spacing: 0.083\n')
    return truth, bag, start


def test_a_start_without_any_grasp_begins_at_the_first_contact_and_says_so(wide, tmp_path):
    """Issue 26 section 2: 27 mm for a 41 mm object was 'fitted nothing' with exit 0."""
    truth, bag, start = wide
    run = softfinger('fit', bag, '--fit', 'young_modulus,object_width,right_offset,left_offset',
                     '--effort', '--params-file', start, '--out', tmp_path / 'fitted.yaml')
    assert run.returncode == 0, run.stderr
    match = re.search(r'the start has no grasp at any measured sample: object_width starts at '
                      r'(\S+) m instead, from the first contact at (\S+) s', run.stdout)
    assert match, run.stdout
    # the span at the first contact of the true gripper, from its driver positions
    assert abs(float(match.group(1)) - truth.object_width) < 5e-3
    found = estimates(run.stdout)
    _check(found, truth, ['object_width'])
    assert 'no measurement depends on it' not in run.stdout


def test_a_start_that_never_grasps_is_refused_and_writes_nothing(wide, tmp_path):
    _, bag, start = wide
    out = tmp_path / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus', '--effort', '--params-file', start,
                     '--out', out)
    assert run.returncode == 2, (run.stdout, run.stderr)
    assert run.stderr.startswith('softfinger: error: the start model has no grasp at any '
                                 'measured sample: nothing to fit'), run.stderr
    assert not out.exists() and run.stdout == ''


@pytest.fixture(scope='module')
def slipped(tmp_path_factory):
    """Return a recording whose object slipped out from 4 to 7 s while the fingers went on."""
    from softfinger_ros.tools.synthetic_recording import DEMO_TRUTH
    bag = tmp_path_factory.mktemp('slipped') / 'slipped.mcap'
    write_synthetic_recording(bag, DEMO_TRUTH, seed=9, slip=(4.0, 7.0))
    return DEMO_TRUTH, bag


def _fit_slipped(bag, tmp_path, *exclude):
    out = tmp_path / 'fitted.yaml'
    run = softfinger('fit', bag, '--fit', 'young_modulus,' + GEOMETRY, *SENSORS, *exclude,
                     '--out', out)
    return run, out


def test_a_spoiled_interval_is_found_left_out_and_the_fit_is_right(slipped, tmp_path):
    """Issue 26 section 3: by default the slip is found, said, left out, and fitted again."""
    truth, bag = slipped
    run, out = _fit_slipped(bag, tmp_path)
    assert run.returncode == 0, run.stderr
    spans = [(float(a), float(b)) for a, b in re.findall(
        r'left out \w+ residuals far above the noise \(\S+ noise levels, median\) from (\S+) '
        r'to (\S+) s \(--exclude auto\); fitted again', run.stdout)]
    assert spans, run.stdout
    assert min(a for a, _ in spans) == pytest.approx(4.0, abs=0.15)
    assert max(b for _, b in spans) == pytest.approx(7.0, abs=0.15)
    _check(estimates(run.stdout), _with_held_radius(truth), ['young_modulus',
                                                             *GEOMETRY.split(',')])
    assert out.exists()


def test_with_exclude_none_a_spoiled_recording_is_refused(slipped, tmp_path):
    _, bag = slipped
    run, out = _fit_slipped(bag, tmp_path, '--exclude', 'none')
    assert run.returncode == 2 and not out.exists(), run.stdout
    [error] = run.stderr.strip().splitlines()[-1:]
    assert error.startswith('softfinger: error: the model does not explain the recording: ')
    assert re.search(r'force residuals far above the noise \(\S+ noise levels, median\) from '
                     r'(3\.\d+|4\.0\d) to (6\.9\d|7\.\d+) s', error), error
    assert 'no params file written' in error


def test_exclude_given_intervals_leaves_them_out(slipped, tmp_path):
    truth, bag = slipped
    run, out = _fit_slipped(bag, tmp_path, '--exclude', '3.9:7.1')
    assert run.returncode == 0, run.stderr
    assert 'left out 3.90-7.10 s (--exclude)' in run.stdout
    assert 'exclude auto' not in run.stdout
    _check(estimates(run.stdout), _with_held_radius(truth), ['young_modulus',
                                                             *GEOMETRY.split(',')])


def test_the_report_gives_95_percent_intervals_outliers_and_reduced_chi_square(full):
    """On the clean recording: chi-square near 1, the recording's five outliers per channel."""
    _, _, _, run, _ = full
    found = estimates(run.stdout)
    for name, (estimate, error) in found.items():
        line = next(t for t in run.stdout.splitlines() if t.startswith(name + ' '))
        low, high = map(float, re.search(r'\[(\S+), (\S+)\]$', line).groups())
        assert low == pytest.approx(estimate - 1.96 * error, rel=1e-4, abs=1e-12), line
        assert high == pytest.approx(estimate + 1.96 * error, rel=1e-4, abs=1e-12), line
    channels = {'orientation': 1, 'position': 2, 'force': 2, 'effort': 2}
    for kind, count in channels.items():
        row = re.search(rf'^  {kind}\s+\S+\s+\S+\s+\S+\s+\S+\s+(\d+)\s+(\S+)  ', run.stdout,
                        re.MULTILINE)
        assert row, run.stdout
        assert int(row.group(1)) == 5 * count                  # five outliers per channel
        assert 0.7 < float(row.group(2)) < 1.3                 # explained down to the noise


@pytest.mark.parametrize('text', ['7:3', 'a:b', '1', '-1:2', '1:2,'])
def test_a_bad_exclude_is_refused_before_the_bag_is_read(tmp_path, text):
    bag = tmp_path / 'recording.mcap'
    bag.write_bytes(b'not a bag at all')
    run = softfinger('fit', bag, '--fit', 'object_width', '--effort', f'--exclude={text}')
    assert run.returncode == 2 and run.stderr.startswith(
        f'softfinger: error: --exclude {text!r}: expected auto, none or T0:T1'), run.stderr


def test_a_fit_that_does_not_converge_still_gives_its_verdicts(plain, tmp_path):
    """Issue 26 section 1: the one-line error ends with what was held and why."""
    run = softfinger('fit', plain[0], '--fit', 'young_modulus,fingertip_radius,' + GEOMETRY,
                     *SENSORS, '--max-evaluations', '2', '--out', tmp_path / 'out.yaml')
    assert run.returncode == 2 and not (tmp_path / 'out.yaml').exists()
    [error] = run.stderr.strip().splitlines()[-1:]
    assert error.startswith('softfinger: error: the fit did not converge within 2 evaluations'
                            ), error
    assert error.endswith('; fingertip_radius and object_width are not separately identifiable: '
                          'the model depends on 2a + W_obj only (eqs. 17-22); fingertip_radius '
                          'is held at 0.02 m'), error


LEAST_SQUARES_LOG = """
import json
import os

from scipy import optimize

_least_squares = optimize.least_squares


def least_squares(*args, **kwargs):
    result = _least_squares(*args, **kwargs)
    with open(os.environ['LEAST_SQUARES_LOG'], 'a') as log:
        log.write(json.dumps({'nfev': int(result.nfev), 'njev': int(result.njev),
                              'status': int(result.status),
                              'callback': kwargs.get('callback') is not None}) + '\\n')
    return result


optimize.least_squares = least_squares
"""


def test_progress_is_one_line_per_least_squares_iteration_from_its_callback(plain, tmp_path):
    """
    Issue 27 section 4: progress from ``least_squares(callback=...)``, not from the Jacobian.

    The fit runs as a user runs it; a ``sitecustomize`` in that process logs what each
    ``least_squares`` call returned. Every completed iteration of the trust-region method
    evaluates one Jacobian at its accepted iterate (the start's is the first), so a run that
    converged printed njev - 1 lines, numbered 1, 2, ..., with a falling cost and its
    evaluations so far rising to at most the call's nfev: the Jacobians at the estimate (for
    identifiability and the standard errors) print nothing.
    """
    import json
    import os
    hook = tmp_path / 'hook'
    hook.mkdir()
    (hook / 'sitecustomize.py').write_text(LEAST_SQUARES_LOG)
    log = tmp_path / 'least_squares.jsonl'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(hook)] + [p for p in [os.environ.get('PYTHONPATH')] if p]),
        LEAST_SQUARES_LOG=str(log))
    run = subprocess.run([str(BIN / 'softfinger'), 'fit', str(plain[0]), '--fit',
                          'young_modulus,' + GEOMETRY, *SENSORS], capture_output=True,
                         text=True, timeout=240, env=env)
    assert run.returncode == 0, run.stderr
    calls = [json.loads(line) for line in log.read_text().splitlines()]
    assert calls and all(c['callback'] and c['status'] > 0 for c in calls), calls
    lines = [re.fullmatch(r'softfinger fit: iteration (\d+), cost (\S+), (\d+) path '
                          r'evaluations, \S+ s', line) for line in run.stderr.splitlines()]
    assert all(lines), run.stderr
    runs: list[list[tuple[int, float, int]]] = []
    for match in lines:
        iteration, cost, evaluations = int(match[1]), float(match[2]), int(match[3])
        if iteration == 1:
            runs.append([])
        runs[-1].append((iteration, cost, evaluations))
    assert [len(r) for r in runs] == [c['njev'] - 1 for c in calls if c['njev'] > 1], (
        runs, calls)
    for rows, call in zip(runs, [c for c in calls if c['njev'] > 1]):
        assert [i for i, _, _ in rows] == list(range(1, len(rows) + 1))
        costs, evaluations = [c for _, c, _ in rows], [e for _, _, e in rows]
        assert costs == sorted(costs, reverse=True), costs
        assert evaluations == sorted(set(evaluations)) and evaluations[-1] <= call['nfev']
    total = int(re.search(r'^(\d+) evaluations of the path', run.stdout, re.MULTILINE)[1])
    assert sum(c['nfev'] for c in calls) <= total


def test_a_params_file_that_fails_to_be_written_leaves_the_earlier_one_whole(
        plain, tmp_path, monkeypatch):
    """The params file is written to a temporary file renamed over ``--out``, as process does."""
    from softfinger_ros.tools import calibrate
    out = tmp_path / 'fitted.yaml'
    out.write_text('# an earlier fit\n')
    names = 'young_modulus,' + GEOMETRY
    options = {'topic': '/joint_states', 'pose_topic': POSE_TOPIC,
               'wrench_topics': WRENCH_TOPICS, 'effort': True, 'out_yaml': out,
               'out': lambda line: None, 'progress': lambda line: None}

    def full_disk(source, target):
        raise OSError(28, 'No space left on device', str(target))

    with monkeypatch.context() as patch:
        patch.setattr(calibrate.os, 'replace', full_disk)
        with pytest.raises(OSError, match='No space left on device'):
            calibrate.run_fit(plain[0], names, **options)
    assert out.read_text() == '# an earlier fit\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['fitted.yaml']     # no temporary left
    assert calibrate.run_fit(plain[0], names, **options) == 0
    assert out.read_text().startswith('# softfinger fit ')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['fitted.yaml']
    assert dict(read_params_file(out))['/**']['use_effort'] is True
