# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger fit`` and ``softfinger compare``: the model against a real gripper's recording.

``fit`` estimates the requested parameters from one or several recordings
(:func:`~softfinger_ros.core.calibration.fit_recordings`: some names shared, some per
recording), prints each estimate with its standard error, the correlations above 0.9, the
residuals per kind before and after and the identifiability verdicts, and writes a params file
every node's ``--params-file`` takes (one per recording, ``DIR/<bag stem>.yaml``, from several).
The recordings' paths are re-tracked here, on local worker processes or on a Dask cluster
(:func:`parallel_predictions`). ``compare`` prints the residual statistics of the
model as given, without fitting. Both optionally plot measured against predicted and the
residuals over time (:mod:`.calibration_plots`, which imports nothing of this module).
Offline: no middleware. Outputs are written only once everything succeeded.
docs/calibration.md has the workflow.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
import sys
from typing import Callable

import numpy as np
from softfinger_ros.core.calibration import (CHI2_LIMIT, fit_recordings, FitResult, FITTABLE,
                                             noise_level, predict_path, predict_serially,
                                             Recorded, reduced_chi_square, residuals,
                                             spoiled_intervals)
from softfinger_ros.core.sensor_model import CHANNELS, KINDS
from softfinger_ros.io.bounded_input import check_output, Refused
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.measurements import residual_statistics
from softfinger_ros.tools.recording import (read_recording, Recording, recording_values,
                                            RecordingError, shown)
import yaml

OUTLIER_SPREADS = 5.0     # a residual this many robust spreads from the median is an outlier
Z95 = 1.959964            # the two-sided 95 % quantile of the normal distribution
MOST = 0.5                # --exclude auto leaves out at most this part of the recording
LIMIT_FACTORS = (4.0, 8.0)  # the written residual_warn_* / _error_*, in the fitted RMS
# the live status's kind (residual_status.SHOWN) and its limits' name of each fitted kind
LIMIT_NAMES = {'orientation': 'orientation', 'position': 'position', 'force': 'force',
               'effort': 'torque'}


def parse_fit_names(text: str) -> list[str]:
    """Return the names of ``--fit a,b``; RecordingError for none, a repeat, or not fittable."""
    names = [n.strip() for n in text.split(',')]
    fittable = f"(fittable: {', '.join(FITTABLE)})"
    if not any(names):
        raise RecordingError(f'--fit {text!r}: no parameter named {fittable}')
    if not all(names):
        raise RecordingError(f'--fit {text!r}: an empty name between commas {fittable}')
    bad = [n for n in names if n not in FITTABLE]
    if bad:
        raise RecordingError(f"--fit: {', '.join(repr(n) for n in bad)} is not fittable "
                             f'{fittable}')
    repeated = sorted({n for n in names if names.count(n) > 1}, key=names.index)
    if repeated:
        raise RecordingError(f"--fit: {', '.join(repeated)} named more than once")
    return names


def check_max_evaluations(count: int) -> None:
    """Refuse (RecordingError) a ``--max-evaluations`` below one re-tracking of the path."""
    if count < 1:
        raise RecordingError(f'--max-evaluations {count}: must be at least 1 (the number of '
                             're-trackings of the path the fit may take)')


def check_outputs(out_yaml: Path | None, plot: Path | None) -> None:
    """
    Refuse (RecordingError) an ``--out`` or ``--plot`` that cannot be written, before reading.

    ``--out``: a regular file or a new name
    (:func:`~softfinger_ros.io.bounded_input.check_output`) in an existing, writable directory;
    ``--plot``: a directory, or a new one whose first existing ancestor is a writable directory.
    """
    if out_yaml is not None:
        check_out_file(out_yaml)
        if not out_yaml.parent.is_dir():
            raise RecordingError(f'--out {out_yaml}: no directory {out_yaml.parent}')
        if not os.access(out_yaml.parent, os.W_OK):
            raise RecordingError(f'--out {out_yaml}: directory {out_yaml.parent} is not writable')
    if plot is not None:
        check_directory('--plot', plot)


def check_out_file(path: Path) -> None:
    """Refuse (RecordingError) a params file to write that exists and is not a regular file."""
    try:
        check_output(path)
    except Refused as exc:
        raise RecordingError(f'--out {exc}') from None


def write_replacing(path: Path, text: str) -> None:
    """
    Write ``text`` to ``path`` through a temporary file next to it, renamed over it.

    As ``softfinger process`` writes its bag: a crash or a full disk leaves the earlier file (or
    none), never half of the new one.
    """
    temporary = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        temporary.write_text(text)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def check_directory(option: str, path: Path) -> None:
    """Refuse (RecordingError) a directory option that is a file or cannot be created."""
    if path.exists() and not path.is_dir():
        raise RecordingError(f'{option} {path}: exists and is not a directory')
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise RecordingError(f'{option} {path}: {ancestor} is not a directory')
    if not os.access(ancestor, os.W_OK):
        raise RecordingError(f'{option} {path}: directory {ancestor} is not writable')


def describe_recording(recording: Recording) -> list[str]:
    """Return the lines saying what was read and matched."""
    lines = [f'{recording.bag}: {len(recording.path)} JointStates on {recording.topic} '
             f'({recording.seconds:.1f} s)'
             + (f', {recording.skipped} not solved (skipped as the node skips them)'
                if recording.skipped else '')]
    tolerance = recording.config.stamp_tolerance_ns
    for label, count in recording.counts.items():
        lines.append(f'  {label} ({recording.sources[label]}): {count.line(tolerance)}')
    return lines


def channel_residuals(recording: Recording, residual_sets: list[np.ndarray]
                      ) -> list[tuple[str, str, np.ndarray]]:
    """
    Return (kind, channel name, finite residuals in path order) of every measured channel.

    ``residual_sets``: the residuals of each of the recording's measurement sets, in order.
    """
    rows = []
    for kind, names in CHANNELS.items():
        sets = [(m, r) for m, r in zip(recording.measurements, residual_sets) if m.kind == kind]
        for c, name in enumerate(names):
            parts = [r[m.channel == c] for m, r in sets]
            values = np.concatenate(parts) if parts else np.zeros(0)
            values = values[np.isfinite(values)]
            if len(values):
                rows.append((kind, name, values))
    return rows


def _inliers(values: np.ndarray) -> np.ndarray:
    """Return which residuals are within :data:`OUTLIER_SPREADS` robust spreads of the median."""
    spread = residual_statistics(values).robust_spread
    return np.abs(values - np.median(values)) <= OUTLIER_SPREADS * spread


def statistics_table(recording: Recording, residual_sets: list[np.ndarray]) -> list[str]:
    """Return the residual statistics of every channel, as ``compare`` prints them."""
    lines = [f"{'measurement':<22}{'n':>7}{'RMS':>11}{'RMS w/o outl.':>15}{'max':>11}"
             f"{'mean':>11}{'noise':>11}{'outliers':>10}  unit"]
    for kind, name, values in channel_residuals(recording, residual_sets):
        factor, unit = shown(kind, recording)
        stats = residual_statistics(values)
        inliers = _inliers(values)
        clean = residual_statistics(values[inliers])
        noise = noise_level(values, np.zeros(len(values), dtype=int))
        lines.append(f"{kind + ' ' + name:<22}{stats.count:>7}{stats.rms * factor:>11.4g}"
                     f'{clean.rms * factor:>15.4g}{stats.max_abs * factor:>11.4g}'
                     f'{stats.bias * factor:>11.4g}'
                     f'{(math.nan if noise is None else noise * factor):>11.4g}'
                     f'{int((~inliers).sum()):>10}  {unit}')
    return lines


def run_compare(bag, *, params_file=None, topic: str, pose_topic=None, wrench_topics=None,
                effort: bool = False, plot: Path | None = None,
                out: Callable[[str], None] = print) -> int:
    """``softfinger compare``: print the residual statistics; return the exit status."""
    check_outputs(None, plot)
    values = recording_values(params_file, pose_topic=pose_topic, wrench_topics=wrench_topics,
                              effort=effort)
    recording = read_recording(bag, values, topic=topic)
    prediction = predict_path(recording.start, recording.path)
    residual_sets = [residuals(m, prediction) for m in recording.measurements]
    lines = describe_recording(recording)
    missing = sum(int((~np.isfinite(r)).sum()) for r in residual_sets)
    if missing:
        lines.append(f'  {missing} matched values without a prediction (no valid grasp '
                     'there): left out')
    lines.append('residuals (measured - predicted):')
    lines += ['  ' + line for line in statistics_table(recording, residual_sets)]
    written = []
    if plot is not None:
        from softfinger_ros.tools.calibration_plots import plot_recording
        written = plot_recording(plot, recording, [('model', prediction)])
    for line in lines:
        out(line)
    for path in written:
        out(f'wrote {path}')
    return 0


def fit_report(recording: Recording, result: FitResult) -> list[str]:
    """Return the printed report of a fit."""
    requested = result.fitted + [name for name, _ in result.held]
    units = {k: shown(k, recording, requested) for k in result.noise}
    noise = ', '.join(f'{k} {result.noise[k] * units[k][0]:.3g} {units[k][1]}'
                      for k in KINDS if k in result.noise)
    lines = [f"fitted {', '.join(result.fitted) or 'nothing'}; noise levels (from consecutive "
             f'residuals): {noise}']
    lines += [f'  {note}' for note in result.notes]
    lines += [f'  {verdict}' for _, verdict in result.held]
    lines.append(f'{result.evaluations} evaluations of the path in {result.seconds:.1f} s '
                 f'({result.message}); condition number {result.condition_number:.3g}')
    lines.append(f"{'parameter':<20}{'start':>16}{'estimate':>16}{'standard error':>16} unit"
                 '  [95 % interval]')
    for name in result.fitted:
        start, estimate = result.start.value(name), result.estimate.value(name)
        error = result.standard_errors[name]
        line = (f'{name:<20}{start:>16.6g}{estimate:>16.6g}{error:>16.3g} {FITTABLE[name].unit}')
        if FITTABLE[name].offset:
            line += f'  ({math.degrees(estimate):+.3f} +- {math.degrees(error):.3f} deg)'
        line += f'  [{estimate - Z95 * error:.6g}, {estimate + Z95 * error:.6g}]'
        lines.append(line)
    for name, value, error, unit in result.combinations:
        lines.append(f'determined: {name} = {value:.6g} +- {error:.3g} {unit}')
    lines.append('correlations above 0.9: ' + (', '.join(
        f'{a} ~ {b} {rho:+.3f}' for a, b, rho in result.correlations) or 'none'))
    lines.append(f"residual RMS{'before':>18}{'after':>12}{'after w/o outliers':>20}"
                 f"{'noise':>10}{'outliers':>10}{'chi2/n':>9}")
    for kind in KINDS:
        if kind not in result.residuals_before:
            continue
        factor, unit = units[kind]
        before = residual_statistics(result.residuals_before[kind]).rms * factor
        after = result.residuals_after[kind]
        after = after[np.isfinite(after)]
        inliers = _inliers(after)
        clean = residual_statistics(after[inliers]).rms * factor
        chi2 = result.chi_square.get(kind, math.nan)
        lines.append(f'  {kind:<12}{before:>16.4g}{residual_statistics(after).rms * factor:>12.4g}'
                     f'{clean:>20.4g}{result.noise[kind] * factor:>10.3g}'
                     f'{int((~inliers).sum()):>10}{chi2:>9.3g}  {unit}')
    if any(result.excluded.values()):
        lines.append('  left out (no valid grasp at the start nor at the estimate): ' + ', '.join(
            f'{n} {k}' for k, n in result.excluded.items() if n))
    lines.append(limits_line(residual_limits(recording, result)))
    return lines


def residual_limits(recording: Recording, result: FitResult) -> dict[str, float]:
    """
    Return the ``residual_warn_*`` / ``residual_error_*`` of the measured kinds, scaled from noise.

    A kind's noise RMS is the larger of its noise level and the fitted residuals' RMS, outliers
    included (a window of the right model holds them too), in what the live status compares:
    the orientation [rad], the centre's distance (sqrt 2 times the per-axis RMS) [m], each
    fingertip's force [N], the joint torques (efforts / effort scale) [N m]. WARN and ERROR are
    :data:`LIMIT_FACTORS` times it.
    """
    limits = {}
    for kind, name in LIMIT_NAMES.items():
        if kind not in result.noise:
            continue
        after = result.residuals_after[kind]
        after = after[np.isfinite(after)]
        rms = max(result.noise[kind], residual_statistics(after).rms)
        if kind == 'position':
            rms *= math.sqrt(2.0)
        elif kind == 'effort':
            rms /= min(abs(result.estimate.right_effort_scale),
                       abs(result.estimate.left_effort_scale))
        for level, factor in zip(('warn', 'error'), LIMIT_FACTORS):
            limits[f'residual_{level}_{name}'] = float(f'{factor * rms:.3g}')
    return limits


def limits_line(limits: dict[str, float]) -> str:
    """Return the report's line of the written residual limits."""
    shown_as = {'orientation': (180.0 / math.pi, 'deg'), 'position': (1e3, 'mm'),
                'force': (1.0, 'N'), 'torque': (1.0, 'N m')}
    parts = [f'{name} {limits[f"residual_warn_{name}"] * factor:.3g} / '
             f'{limits[f"residual_error_{name}"] * factor:.3g} {unit}'
             for name, (factor, unit) in shown_as.items() if f'residual_warn_{name}' in limits]
    return (f'model residual limits WARN / ERROR ({LIMIT_FACTORS[0]:g} / {LIMIT_FACTORS[1]:g} '
            f"x the fitted residual RMS, outliers included): {', '.join(parts)}")


class _Quoted(str):
    """A string value of the params file: single-quoted, as it always was."""


class _ParamsDumper(yaml.SafeDumper):
    """``yaml.safe_dump`` with string values single-quoted (the names stay plain), lists flow."""


_ParamsDumper.add_representer(_Quoted, lambda dumper, value: dumper.represent_scalar(
    'tag:yaml.org,2002:str', value, style="'"))
_ParamsDumper.add_representer(list, lambda dumper, value: dumper.represent_sequence(
    'tag:yaml.org,2002:seq', value, flow_style=True))


def _quoted(value):
    """Return ``value`` with its strings (in lists too) as :class:`_Quoted`."""
    if isinstance(value, str):
        return _Quoted(value)
    return [_quoted(v) for v in value] if isinstance(value, list) else value


def _yaml_line(name: str, value) -> list[str]:
    """Return ``name: value`` as YAML (lists in flow style), one line unless a string breaks."""
    text = yaml.dump({name: _quoted(value)},
                     Dumper=_ParamsDumper, default_flow_style=False, sort_keys=False,
                     width=math.inf, allow_unicode=True)
    return text.rstrip('\n').split('\n')


def params_files_of(params_file, bags) -> list:
    """
    Return the params file of each bag: none, one for all, or one per bag in their order.

    A file per bag gives each object its own measurement parameters (its ``marker_offset``,
    topics) and start values; RecordingError for another count.
    """
    given = [] if params_file is None else (
        [params_file] if isinstance(params_file, (str, Path)) else list(params_file))
    if len(given) in (0, 1):
        return (given or [None]) * len(bags)
    if len(given) != len(bags):
        raise RecordingError(f'--params-file given {len(given)} times for {len(bags)} bags: '
                             'give one for all the bags or one per bag, in their order')
    return given


def check_shared_values(files, values, per_recording) -> None:
    """
    Refuse per-bag params files that disagree on a shared model or mapping parameter.

    Only the names of ``--per-recording`` and the measurement parameters may differ by bag.
    """
    shared = [spec.name for spec in (parameter_specs.MODEL_PARAMETERS
                                     + parameter_specs.MAPPING_PARAMETERS)
              if spec.name not in per_recording]
    for f, v in zip(files[1:], values[1:]):
        for name in shared:
            if v[name] != values[0][name]:
                raise RecordingError(
                    f'{f}: {name} {v[name]!r} differs from {values[0][name]!r} in {files[0]}: '
                    'a shared parameter has one value for all the bags (or fit it '
                    '--per-recording)')


def params_yaml(recording: Recording, result: FitResult, command: str) -> str:
    """
    Return a ROS 2 params file of the fitted model, mapping and measurement parameters.

    One ``/**`` section, so every node takes what it declares; load it after your own file.
    """
    values = dict(recording.values)
    for name in result.fitted:
        values[name] = float(result.estimate.value(name))
    limits = residual_limits(recording, result)
    values.update(limits)
    lines = [f'# {command}',
             '# the fitted gripper: load it after your own params file, e.g.',
             '#   solver_node --ros-args --params-file config/softfinger.yaml --params-file '
             'THIS_FILE',
             '/**:', '  ros__parameters:']
    errors = result.standard_errors
    for spec in (parameter_specs.MODEL_PARAMETERS + parameter_specs.MAPPING_PARAMETERS
                 + parameter_specs.MEASUREMENT_PARAMETERS
                 + parameter_specs.RESIDUAL_PARAMETERS):
        note = (f'  # fitted, standard error {errors[spec.name]:.3g}' if spec.name in errors
                else '')
        note += (f'  # {LIMIT_FACTORS[spec.name.startswith("residual_error")]:g} x the fitted '
                 'residual RMS' if spec.name in limits else '')
        note += '  # held: see the fit' if spec.name in dict(result.held) else ''
        entry = ['    ' + line for line in _yaml_line(spec.name, values[spec.name])]
        lines += entry[:-1] + [entry[-1] + note]
    return '\n'.join(lines) + '\n'


def _stderr_progress() -> Callable[[str], None]:
    """Return a progress printer: one line rewritten in place on a terminal, else lines."""
    terminal = sys.stderr.isatty()

    def say(text: str) -> None:
        if terminal:
            print(f'\r\033[K{text}', end='', file=sys.stderr, flush=True)
        elif text:
            print(text, file=sys.stderr, flush=True)
    return say


def parse_exclude(text: str):
    """Return ``--exclude``: 'auto', 'none' or [(t0, t1)] [s]; RecordingError otherwise."""
    if text in ('auto', 'none'):
        return text
    intervals = []
    for part in text.split(','):
        first, sep, last = part.partition(':')
        try:
            t0, t1 = float(first), float(last)
        except ValueError:
            t0 = t1 = math.nan
        if not sep or not (math.isfinite(t0) and math.isfinite(t1) and 0.0 <= t0 < t1):
            raise RecordingError(f'--exclude {text!r}: expected auto, none or T0:T1[,T0:T1...] '
                                 f'in seconds from the first JointState (0 <= T0 < T1), got '
                                 f'{part!r}')
        intervals.append((t0, t1))
    return intervals


def _within(path, intervals, ns: bool = False) -> np.ndarray:
    """Return the path samples inside any interval (seconds from the first stamp, or ns)."""
    stamps = path.stamps_ns - (0 if ns else int(path.stamps_ns[0]))
    inside = np.zeros(len(path), dtype=bool)
    for t0, t1 in intervals:
        lo, hi = (t0, t1) if ns else (round(t0 * 1e9), round(t1 * 1e9))
        inside |= (stamps >= lo) & (stamps <= hi)
    return inside


def _spoiled_text(path, item) -> str:
    """Return 'position residuals 60 noise levels (median) from 4.00 to 7.00 s'."""
    kind, t0, t1, level = item
    origin = int(path.stamps_ns[0])
    return (f'{kind} residuals far above the noise ({level:.3g} noise levels, median) from '
            f'{(t0 - origin) / 1e9:.2f} to {(t1 - origin) / 1e9:.2f} s')


def parse_per_recording(text: str | None, names: list[str]) -> list[str]:
    """Return the names of ``--per-recording a,b``: each also in ``--fit``; RecordingError else."""
    if text is None:
        return []
    per = parse_fit_names(text)
    stray = [n for n in per if n not in names]
    if stray:
        raise RecordingError(f"--per-recording: {', '.join(stray)} not in --fit (a name fitted "
                             'per recording must be fitted)')
    return per


def check_parallel(workers: int, scheduler: str | None) -> None:
    """Refuse (RecordingError) ``--workers`` below 1, both options, or a scheduler not tcp://."""
    if workers < 1:
        raise RecordingError(f'--workers {workers}: must be at least 1')
    if scheduler is not None and workers != 1:
        raise RecordingError('give --workers or --scheduler, not both')
    if scheduler is not None and not scheduler.startswith(('tcp://', 'tls://')):
        raise RecordingError(f'--scheduler must be tcp://HOST:PORT, got {scheduler!r}')


def bag_stems(bags: list[Path]) -> list[str]:
    """Return each bag's file stem (its params file's name); RecordingError for a repeat."""
    stems = [Path(bag).stem for bag in bags]
    repeated = sorted({s for s in stems if stems.count(s) > 1}, key=stems.index)
    if repeated:
        raise RecordingError(f"two bags with the stem {', '.join(repeated)}: --out DIR writes "
                             'DIR/<stem>.yaml for each, rename one')
    return stems


def fit_outputs(bags: list[Path], out: Path | None) -> list[Path | None]:
    """Return the params file of each bag: ``--out`` for one, ``--out``/<stem>.yaml for several."""
    if out is None:
        return [None] * len(bags)
    if len(bags) == 1:
        return [out]
    return [out / f'{stem}.yaml' for stem in bag_stems(bags)]


def parallel_predictions(workers: int, scheduler: str | None):
    """
    Return (predict_many, close) re-tracking the recordings' paths on Dask workers.

    The executor of ``softfinger design`` (:func:`~softfinger_ros.tools.design._client`: N
    local processes, or the cluster of ``scheduler``); each path is sent to the workers once.
    (None, None) for one local worker: the paths are re-tracked here.
    """
    from softfinger_ros.tools.design import _client
    client, cluster = _client(workers, scheduler)
    if client is None:
        return None, None
    scattered: dict[int, object] = {}

    def predict_many(jobs):
        for _, path in jobs:
            if id(path) not in scattered:
                scattered[id(path)] = (path, client.scatter(path, broadcast=True))
        futures = client.map(predict_path, [params for params, _ in jobs],
                             [scattered[id(path)][1] for _, path in jobs], pure=False)
        return client.gather(futures)

    def close():
        client.close()
        if cluster is not None:
            cluster.close()
    return predict_many, close


def multi_report(recordings: list[Recording], stems: list[str], results: list[FitResult],
                 per: list[str]) -> list[str]:
    """Return the report of a joint fit: the shared estimates once, then a row per recording."""
    first = results[0]
    shared = [n for n in first.fitted if n not in per]
    requested = [n for r in results for n in r.fitted + [name for name, _ in r.held]]
    lines = [f"fitted {len(results)} recordings jointly: shared {', '.join(shared) or 'nothing'}"
             f"; per recording {', '.join(per) or 'nothing'}"]
    verdicts = list(dict.fromkeys(v for r in results for _, v in r.held))
    lines += [f'  {stem}: {note}' for stem, r in zip(stems, results) for note in r.notes]
    lines += [f'  {verdict}' for verdict in verdicts]
    lines.append(f'{first.evaluations} evaluations of the {len(results)} paths in '
                 f'{first.seconds:.1f} s ({first.message}); condition number '
                 f'{first.condition_number:.3g}')
    lines.append(f"{'shared parameter':<20}{'start':>16}{'estimate':>16}{'standard error':>16} "
                 'unit  [95 % interval]')
    for name in shared:
        start, estimate = first.start.value(name), first.estimate.value(name)
        error = first.standard_errors[name]
        line = f'{name:<20}{start:>16.6g}{estimate:>16.6g}{error:>16.3g} {FITTABLE[name].unit}'
        if FITTABLE[name].offset:
            line += f'  ({math.degrees(estimate):+.3f} +- {math.degrees(error):.3f} deg)'
        lines.append(line + f'  [{estimate - Z95 * error:.6g}, {estimate + Z95 * error:.6g}]')
    lines.append('correlations above 0.9: ' + (', '.join(
        f'{a} ~ {b} {rho:+.3f}' for a, b, rho in first.correlations) or 'none'))
    lines.append('per recording: its own estimates +- standard error; residual RMS after the '
                 'fit, outliers, chi2/n per kind')
    for recording, stem, result in zip(recordings, stems, results):
        parts = [f'{name} {result.estimate.value(name):.6g} +- '
                 f'{result.standard_errors[name]:.3g} {FITTABLE[name].unit}'
                 for name in per if name in result.standard_errors]
        parts += [f'{name} held' for name in per if name in dict(result.held)]
        parts += [f'determined {what} = {value:.6g} +- {error:.3g} {unit}'
                  for what, value, error, unit in result.combinations]
        for kind in KINDS:
            if kind not in result.residuals_after:
                continue
            factor, unit = shown(kind, recording, requested)
            after = result.residuals_after[kind]
            after = after[np.isfinite(after)]
            parts.append(f'{kind} {residual_statistics(after).rms * factor:.4g} {unit}, '
                         f'{int((~_inliers(after)).sum())} outliers, chi2/n '
                         f'{result.chi_square.get(kind, math.nan):.3g}')
        lines.append(f'{stem}: ' + '; '.join(parts))
        if any(result.excluded.values()):
            lines.append(f'  {stem}: left out (no valid grasp at the start nor at the '
                         'estimate): ' + ', '.join(f'{n} {k}' for k, n in result.excluded.items()
                                                   if n))
    return lines


def run_fit(bags, names_text: str, *, per_recording: str | None = None, params_file=None,
            topic: str, pose_topic=None, wrench_topics=None, effort: bool = False,
            out_yaml: Path | None = None, plot: Path | None = None, max_evaluations: int = 100,
            exclude='auto', workers: int = 1, scheduler: str | None = None,
            out: Callable[[str], None] = print,
            progress: Callable[[str], None] | None = None) -> int:
    """
    ``softfinger fit``: fit, check the residuals, print the report, write the outputs.

    ``bags``: one or several; with several, the names of ``per_recording`` are fitted per bag,
    ``out_yaml`` and ``plot`` are directories (``<stem>.yaml``, ``<stem>/``). ``exclude``: 'auto'
    (spoiled intervals left out and fitted again), 'none' (refused), or [(t0, t1)] seconds from
    the first JointState to leave out (one bag only). ``workers`` / ``scheduler``: where the
    paths are re-tracked (:func:`parallel_predictions`).
    """
    bags = [Path(bags)] if isinstance(bags, (str, Path)) else [Path(b) for b in bags]
    several = len(bags) > 1
    names = parse_fit_names(names_text)
    per = parse_per_recording(per_recording, names)
    stems = bag_stems(bags) if several else [bags[0].stem]
    if isinstance(exclude, str):
        exclude = parse_exclude(exclude)
    if several and exclude not in ('auto', 'none'):
        raise RecordingError('--exclude T0:T1 with several bags: give auto or none (each '
                             'recording is checked on its own), or fit that bag alone')
    check_max_evaluations(max_evaluations)
    check_parallel(workers, scheduler)
    if several:
        for option, path in (('--out', out_yaml), ('--plot', plot)):
            if path is not None:
                check_directory(option, path)
        for path in fit_outputs(bags, out_yaml):
            if path is not None:
                check_out_file(path)
    else:
        check_outputs(out_yaml, plot)
    files = params_files_of(params_file, bags)
    values = [recording_values(f, pose_topic=pose_topic, wrench_topics=wrench_topics,
                               effort=effort) for f in files]
    check_shared_values(files, values, per)
    recordings = [read_recording(bag, v, topic=topic) for bag, v in zip(bags, values)]
    say = progress or _stderr_progress()

    def report(iteration, evaluations, cost, seconds):
        say(f'softfinger fit: iteration {iteration}, cost {cost:.6g}, {evaluations} path '
            f'evaluations, {seconds:.1f} s')

    left_out = [np.zeros(len(r.path), dtype=bool) for r in recordings]
    for t0, t1 in ([] if exclude in ('auto', 'none') else exclude):
        left_out[0] |= _within(recordings[0].path, [(t0, t1)])
    predict_many, close = parallel_predictions(workers, scheduler)

    def fit() -> list[FitResult]:
        recorded = [Recorded(r.path, r.measurements, r.start, out_ if out_.any() else None,
                             stem) for r, out_, stem in zip(recordings, left_out, stems)]
        return fit_recordings(recorded, names, per, progress=report,
                              max_evaluations=max_evaluations,
                              predict_many=predict_many or predict_serially)

    def spoiled_of(results):
        return [spoiled_intervals(r.path, r.measurements, result.after_sets, result.noise)
                for r, result in zip(recordings, results)]

    notes: list[list[str]] = [[f'left out {t0:.2f}-{t1:.2f} s (--exclude)' for t0, t1 in
                               ([] if exclude in ('auto', 'none') else exclude)]]
    notes += [[] for _ in recordings[1:]]
    try:
        results = fit()
        spoiled = spoiled_of(results)
        again = False
        for i, (r, found) in enumerate(zip(recordings, spoiled)):
            spoiled_out = left_out[i] | _within(r.path, [(a, b) for _, a, b, _ in found],
                                                ns=True)
            if found and exclude == 'auto' and spoiled_out.mean() <= MOST:
                left_out[i], again = spoiled_out, True
                notes[i] += [f'left out {_spoiled_text(r.path, item)} (--exclude auto); fitted '
                             'again' for item in found]
        if again:
            results = fit()
            spoiled = spoiled_of(results)
    finally:
        say('')
        if close is not None:
            close()
    unexplained = []
    for stem, r, result, found, mine in zip(stems, recordings, results, spoiled, notes):
        chi2 = {kind: reduced_chi_square(result.residuals_after[kind], result.noise[kind])
                for kind in result.residuals_after}
        what = [f'{kind} reduced chi-square {value:.3g}' for kind, value in chi2.items()
                if value > CHI2_LIMIT] + [_spoiled_text(r.path, item) for item in found]
        unexplained += [f'{stem}: {w}' if several else w for w in what]
        result.notes.extend(mine)
        result.chi_square = chi2
    lines = [line for r in recordings for line in describe_recording(r)]
    lines += (multi_report(recordings, stems, results, per) if several
              else fit_report(recordings[0], results[0]))
    if unexplained:
        for line in lines:
            out(line)
        hint = ('' if exclude == 'auto' else
                '; --exclude auto leaves such intervals out, --exclude T0:T1 given ones')
        raise RecordingError(f"the model does not explain the recording{'s' * several}: "
                             + '; '.join(unexplained) + f': no params file written{hint}')
    command = (f"softfinger fit {' '.join(str(b) for b in bags)} --fit {','.join(names)}"
               + (f" --per-recording {','.join(per)}" if per else ''))
    texts = [(path, params_yaml(r, result, command)) for path, r, result
             in zip(fit_outputs(bags, out_yaml), recordings, results) if path is not None]
    written = []
    if texts and several:
        out_yaml.mkdir(parents=True, exist_ok=True)
    for path, text in texts:
        write_replacing(path, text)
        written.append(path)
    if plot is not None:
        from softfinger_ros.tools.calibration_plots import plot_recording
        for stem, r, result in zip(stems, recordings, results):
            written += plot_recording(plot / stem if several else plot, r, [
                ('before', predict_path(result.start, r.path)),
                ('after', predict_path(result.estimate, r.path))], names)
    for line in lines:
        out(line)
    for path in written:
        out(f'wrote {path}')
    return 0
