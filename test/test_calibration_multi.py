# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger fit`` of several recordings at once (issue 26 section 4), through the command line.

Three synthetic recordings of one gripper (E x 0.6, L, W_fi and the offsets off) grasping
objects of three widths: the shared E, L, W_fi and offsets and each object's 2a + W_obj must
come back within three standard errors and a stated tolerance, each bag get its own params file
that the nodes' reader takes, and a parallel run (local processes, a Dask cluster) write the
serial run's files byte for byte.
"""
import math
from pathlib import Path
import re

import pytest
from softfinger_ros.logic.params_file import read_params_file
from softfinger_ros.tools.recording import recording_values
from softfinger_ros.tools.synthetic_recording import (DEMO_TRUTH, POSE_TOPIC,
                                                      write_synthetic_recording)
from test_calibration_commands import estimates, SENSORS, softfinger, TOLERANCE


WIDTHS = {'narrow': 0.024, 'middle': 0.030, 'wide': 0.036}     # [m] the objects
SHARED = ('young_modulus', 'finger_length', 'finger_spacing', 'right_offset', 'left_offset')
NAMES = 'young_modulus,fingertip_radius,' + ','.join(SHARED[1:]) + ',object_width'
TRUTH = DEMO_TRUTH.with_values({'finger_length': DEMO_TRUTH.finger_length - 0.001,
                                'left_offset': math.radians(-1.0)})


def _rows(stdout: str) -> dict[str, str]:
    """Return stem -> its row of the report."""
    return dict(re.findall(r'^(\w+): (object_width .*|young_modulus .*)$', stdout, re.MULTILINE))


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('objects')
    paths = []
    for seed, (stem, width) in enumerate(WIDTHS.items()):
        paths.append(tmp / f'{stem}.mcap')
        write_synthetic_recording(paths[-1], TRUTH.with_values({'object_width': width}),
                                  seed=20 + seed)
    return paths


@pytest.fixture(scope='module')
def joint(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp('joint') / 'fitted'
    run = softfinger('fit', *bags, '--fit', NAMES, '--per-recording', 'object_width', *SENSORS,
                     '--out', out)
    return run, out


def test_shared_and_per_object_parameters_are_recovered(joint):
    run, _ = joint
    assert run.returncode == 0, run.stderr
    found = estimates(run.stdout)
    for name in SHARED:
        estimate, error = found[name]
        true = TRUTH.value(name)
        assert abs(estimate - true) < 3.0 * error, (name, estimate, true, error)
        assert abs(estimate - true) < TOLERANCE[name], (name, estimate, true)
    # the shared table once; one row per recording with its width and 2a + W_obj
    assert run.stdout.count('\nyoung_modulus ') == 1
    rows = _rows(run.stdout)
    assert sorted(rows) == sorted(WIDTHS)
    for stem, width in WIDTHS.items():
        span, error = map(float, re.search(r'determined 2 fingertip_radius \+ object_width = '
                                           r'(\S+) \+- (\S+) m', rows[stem]).groups())
        true = 2 * TRUTH.fingertip_radius + width
        assert abs(span - true) < 3.0 * error and abs(span - true) < 2e-4, (stem, span, error)
        assert re.search(r'effort \S+ N m, \d+ outliers, chi2/n (0\.[6-9]|1\.[0-4])', rows[stem])
    assert ('fingertip_radius and object_width are not separately identifiable: the model '
            'depends on 2a + W_obj only') in run.stdout


def test_every_bag_gets_its_own_params_file_that_the_nodes_take(joint):
    run, out = joint
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(f'{s}.yaml' for s in WIDTHS)
    found = estimates(run.stdout)
    rows = _rows(run.stdout)
    for stem in WIDTHS:
        path = out / f'{stem}.yaml'
        assert f'wrote {path}' in run.stdout
        values = recording_values(path)     # stability_node's values, by the node's checks
        width = float(re.search(r'object_width (\S+) \+-', rows[stem]).group(1))
        assert values['object_width'] == pytest.approx(width, rel=1e-5)
        for name in SHARED:
            assert values[name] == pytest.approx(found[name][0], rel=1e-5, abs=1e-9)
        section = dict(read_params_file(path))['/**']
        assert section['pose_topic'] == POSE_TOPIC and section['use_effort'] is True


def test_a_per_recording_name_the_data_cannot_determine_is_held_and_reported(bags, tmp_path):
    """Poses alone do not determine E: each recording's own E is held, said, never written."""
    out = tmp_path / 'fitted'
    run = softfinger('fit', *bags, '--fit', 'young_modulus,object_width,right_offset,'
                     'left_offset', '--per-recording', 'young_modulus,object_width',
                     '--pose-topic', POSE_TOPIC, '--out', out)
    assert run.returncode == 0, run.stderr
    rows = _rows(run.stdout)
    for stem in WIDTHS:
        assert (f'{stem}: young_modulus is not identifiable from object poses alone: the '
                'equilibrium does not depend on E') in run.stdout
        assert 'young_modulus held' in rows[stem]
        text = (out / f'{stem}.yaml').read_text()
        assert re.search(r'young_modulus: 304000\.0  # held: see the fit', text), text
        assert re.search(r'object_width: \S+  # fitted', text)
    assert 'shared right_offset, left_offset; per recording young_modulus, object_width' \
        in run.stdout


def test_serial_local_workers_and_a_dask_cluster_write_the_same_files(bags, tmp_path):
    from distributed import LocalCluster
    args = ['fit', *bags[:2], '--fit', NAMES, '--per-recording', 'object_width', *SENSORS]
    serial = softfinger(*args, '--out', tmp_path / 'serial')
    local = softfinger(*args, '--out', tmp_path / 'local', '--workers', '2')
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address='127.0.0.1:0') as cluster:
        remote = softfinger(*args, '--out', tmp_path / 'cluster', '--scheduler',
                            cluster.scheduler_address)
    for run in (serial, local, remote):
        assert run.returncode == 0, run.stderr
    for bag in bags[:2]:
        name = f'{Path(bag).stem}.yaml'
        written = (tmp_path / 'serial' / name).read_bytes()
        assert b'object_width' in written
        assert (tmp_path / 'local' / name).read_bytes() == written
        assert (tmp_path / 'cluster' / name).read_bytes() == written


def test_a_spoiled_recording_among_several_is_found_by_its_name(bags, tmp_path):
    slipped = tmp_path / 'slipped.mcap'
    write_synthetic_recording(slipped, TRUTH.with_values({'object_width': 0.027}), seed=31,
                              slip=(4.0, 7.0))
    args = ['fit', bags[0], slipped, '--fit', 'young_modulus,' + ','.join(SHARED[1:])
            + ',object_width', '--per-recording', 'object_width', *SENSORS]
    run = softfinger(*args, '--out', tmp_path / 'auto')
    assert run.returncode == 0, run.stderr
    spans = [(float(a), float(b)) for a, b in re.findall(
        r'slipped: left out \w+ residuals far above the noise \(\S+ noise levels, median\) '
        r'from (\S+) to (\S+) s \(--exclude auto\); fitted again', run.stdout)]
    assert spans and min(a for a, _ in spans) == pytest.approx(4.0, abs=0.15), run.stdout
    assert 'narrow: left out' not in run.stdout
    found = estimates(run.stdout)
    for name in SHARED:
        assert abs(found[name][0] - TRUTH.value(name)) < 3.0 * found[name][1], name
    refused = softfinger(*args, '--exclude', 'none', '--out', tmp_path / 'none')
    assert refused.returncode == 2 and not (tmp_path / 'none').exists()
    assert re.search(r'the model does not explain the recordings: slipped: \w+ residuals far '
                     r'above the noise', refused.stderr), refused.stderr


@pytest.mark.parametrize('case', ['same stem', 'exclude intervals', 'per not fitted',
                                  'out is a file', 'workers'])
def test_several_bags_refused_before_reading_exit_2_nothing_written(bags, tmp_path, case):
    other = tmp_path / 'other'
    other.mkdir()
    twin = other / bags[0].name
    twin.write_bytes(bags[0].read_bytes())
    afile = tmp_path / 'afile'
    afile.write_text('x')
    out = tmp_path / 'out'
    fit = ['--fit', 'object_width,right_offset', *SENSORS]
    args, message = {
        'same stem': ([bags[0], twin, *fit, '--out', out], 'two bags with the stem narrow'),
        'exclude intervals': ([*bags, *fit, '--exclude', '1:2', '--out', out],
                              '--exclude T0:T1 with several bags'),
        'per not fitted': ([*bags, *fit, '--per-recording', 'young_modulus', '--out', out],
                           '--per-recording: young_modulus not in --fit'),
        'out is a file': ([*bags, *fit, '--out', afile], f'--out {afile}: exists and is not a '
                                                         'directory'),
        'workers': ([*bags, *fit, '--workers', '0', '--out', out], '--workers 0: must be at '
                                                                   'least 1'),
    }[case]
    run = softfinger('fit', *args)
    assert run.returncode == 2, run.stdout
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'softfinger: error: {message}'), lines
    assert not out.exists() and afile.read_text() == 'x'


def _marker_params(path: Path, marker_offset, finger_length=None) -> Path:
    extra = f'\n    finger_length: {finger_length!r}' if finger_length is not None else ''
    path.write_text('/**:\n  ros__parameters:\n'
                    f'    marker_offset: {list(marker_offset)!r}{extra}\n')
    return path


def test_each_object_its_own_marker_offset_from_its_own_params_file(tmp_path):
    """A params file per bag: each object's marker_offset; one file for all does not fit."""
    offsets = {'cup': (0.012, -0.004, 0.0), 'box': (-0.008, 0.006, 0.0)}     # [m, m, rad]
    widths = {'cup': 0.026, 'box': 0.034}
    bags, files = [], []
    for seed, stem in enumerate(offsets):
        bags.append(tmp_path / f'{stem}.mcap')
        write_synthetic_recording(bags[-1], TRUTH.with_values({'object_width': widths[stem]}),
                                  seed=40 + seed, marker_offset=offsets[stem])
        files.append(_marker_params(tmp_path / f'{stem}_start.yaml', offsets[stem]))
    fit = ['--fit', NAMES, '--per-recording', 'object_width', *SENSORS]
    run = softfinger('fit', *bags, *fit, '--params-file', files[0], '--params-file', files[1],
                     '--out', tmp_path / 'fitted')
    assert run.returncode == 0, run.stderr
    rows = _rows(run.stdout)
    for stem, width in widths.items():
        fitted = recording_values(tmp_path / 'fitted' / f'{stem}.yaml')
        assert fitted['marker_offset'] == pytest.approx(list(offsets[stem]))
        estimate = float(re.search(r'object_width (\S+) \+-', rows[stem]).group(1))
        # a is held at its start, the truth's: the width is the object's
        assert estimate == pytest.approx(width, abs=2e-4), (stem, estimate)
    # the cup's offset for both: the box's centre is 2.3 cm off, against 0.2 mm of noise
    shared = softfinger('fit', *bags, *fit, '--params-file', files[0], '--exclude', 'none',
                        '--out', tmp_path / 'one')
    assert shared.returncode == 2 and not (tmp_path / 'one').exists(), shared.stdout
    chi2 = float(re.search(r'box: position reduced chi-square (\S+);', shared.stderr).group(1))
    assert chi2 > 100.0, shared.stderr


@pytest.mark.parametrize('case', ['count', 'shared value'])
def test_per_bag_params_files_that_do_not_fit_the_bags_are_refused(bags, tmp_path, case):
    first = _marker_params(tmp_path / 'a.yaml', (0.0, 0.0, 0.0))
    other = _marker_params(tmp_path / 'b.yaml', (0.0, 0.0, 0.0),
                           finger_length=TRUTH.finger_length + 0.002)
    files, message = {
        'count': ([first, first], '--params-file given 2 times for 3 bags'),
        'shared value': ([first, other, first], f'{other}: finger_length'),
    }[case]
    out = tmp_path / 'out'
    run = softfinger('fit', *bags, '--fit', 'object_width', '--per-recording', 'object_width',
                     *SENSORS, *[a for f in files for a in ('--params-file', f)], '--out', out)
    assert run.returncode == 2, run.stdout
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'softfinger: error: {message}'), lines
    assert not out.exists()


def test_a_bags_params_file_that_is_a_directory_is_refused_before_reading(bags, tmp_path):
    """Each ``--out DIR/<stem>.yaml`` is checked as one ``--out`` file is, before reading."""
    out = tmp_path / 'out'
    taken = out / f'{bags[0].stem}.yaml'
    taken.mkdir(parents=True)
    run = softfinger('fit', *bags, '--fit', 'object_width,right_offset', *SENSORS, '--out', out)
    assert run.returncode == 2, run.stdout
    lines = run.stderr.strip().splitlines()
    assert lines == [f'softfinger: error: --out {taken}: not a regular file (a directory): '
                     'refusing to write it'], lines
    assert [p.name for p in out.iterdir()] == [taken.name] and not any(taken.iterdir())
