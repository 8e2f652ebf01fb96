# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``model residual`` status: the model's predictions against live measurements (REP-107).

:class:`ResidualMonitor` takes the JointState stamps, the solver's predictions for them
(:func:`~softfinger_ros.logic.measurements.predicted_observables`) and the measurements
(:mod:`~softfinger_ros.logic.measurements`), in any order. A measurement is resolved once a
JointState later than its stamp plus the tolerance has arrived (or after ``MAX_WAIT``): it is
matched to the nearest JointState within the tolerance, and compared with that input's
prediction; otherwise it is counted as unmatched (no JointState near enough), without a grasp
(open fingers: no pose to compare), or without a prediction (the solver published nothing for
that input: no valid grasp). The status reports, over the last ``window`` seconds, the RMS,
largest and mean error of each kind -- orientation [deg], position [mm], force along the
fingertips' axes [N], joint torque [N m] -- and its level against the thresholds: a growing
disagreement is slip, a wrong object width or a wrong model. Without measurement topics it is
OK and says so; with them, silence is never OK: after ``window`` without a measurement it is STALE
("no measurement for 3.2 s"), and an ERROR stays ERROR until a window with compared measurements
says otherwise. stability_node runs it on the wall clock, ``softfinger process`` on bag time.
"""
from __future__ import annotations

from bisect import bisect_left
from collections import deque
from dataclasses import dataclass
import math
import time
from typing import Any, Callable, Mapping

from softfinger_ros.core.sensor_model import wrapped
from softfinger_ros.logic.measurements import (effort_sample, MeasurementConfig,
                                               MeasurementRejected, pose_sample,
                                               residual_statistics, SIDES, wrench_sample)
from softfinger_ros.logic.message_conversion import stamp_to_ns
from softfinger_ros.logic.solver_pipeline import JointMapping
from softfinger_ros.logic.status_reporting import (CheckReport, ERROR, EvaluationContext, OK,
                                                   STALE, WARN, worst)


RESIDUAL_STATUS_NAME = 'model residual'
MAX_WAIT_NS = 1_000_000_000      # a measurement waits at most 1 s for its JointState's output
REFERENCE_CAPACITY = 20_000      # JointState stamps kept (20 s at 1 kHz)
PENDING_CAPACITY = 20_000        # measurements waiting
RESTART_NS = 1_000_000_000       # a JointState stamp this far back: the input restarted (a bag)
# what the status shows of each kind: its name, the factor to the shown unit, the unit
SHOWN = {'orientation': ('orientation error', 180.0 / math.pi, 'deg'),
         'position': ('position error', 1e3, 'mm'),
         'force': ('force error', 1.0, 'N'),
         'effort': ('torque error', 1.0, 'N m')}
OUTCOMES = ('matched', 'unmatched', 'without grasp', 'without prediction')


@dataclass(frozen=True)
class ResidualThresholds:
    """
    WARN and ERROR limits of each kind's RMS error over the window (SI: rad, m, N, N m).

    Orientation 1 / 3 deg, position 1 / 3 mm, force 1 / 3 N, torque 0.05 / 0.15 N m; the window
    is 1 s.
    """

    warn_orientation: float = math.radians(1.0)
    error_orientation: float = math.radians(3.0)
    warn_position: float = 1e-3
    error_position: float = 3e-3
    warn_force: float = 1.0
    error_force: float = 3.0
    warn_torque: float = 0.05
    error_torque: float = 0.15
    window: float = 1.0

    def limits(self, kind: str) -> tuple[float, float]:
        name = 'torque' if kind == 'effort' else kind
        return getattr(self, f'warn_{name}'), getattr(self, f'error_{name}')

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ResidualThresholds:
        """Return the thresholds of parameter values; ValueError unless each WARN <= its ERROR."""
        thresholds = cls(**{name: float(values[f'residual_{name}'])
                            for name in cls.__dataclass_fields__})
        for kind in ('orientation', 'position', 'force', 'torque'):
            warn, error = thresholds.limits(kind)
            if not warn <= error:
                raise ValueError(f'residual_warn_{kind} ({warn!r}) must not exceed '
                                 f'residual_error_{kind} ({error!r})')
        return thresholds


class ResidualMonitor:
    """
    Measurements against the solver's predictions (see the module doc).

    ``clock`` returns the time [ns] that waiting and the window are measured in: monotonic
    (the default) in the node, the bag's log time offline.
    """

    def __init__(self, config: MeasurementConfig, thresholds: ResidualThresholds,
                 clock: Callable[[], int] = time.monotonic_ns):
        self.config, self.thresholds, self.clock = config, thresholds, clock
        self.sources = ((['pose'] if config.pose_topic else [])
                        + [f'{side} wrench' for side, t in zip(SIDES, config.wrench_topics) if t]
                        + (['effort'] if config.use_effort else []))
        self.counts = {s: dict.fromkeys(('received', 'rejected', *OUTCOMES), 0)
                       for s in self.sources}
        self.last_rejection = ''
        self._references: list[int] = []
        self._predictions: dict[int, dict | None] = {}
        self._pending: deque = deque()
        self._window: deque = deque()       # (resolved at [ns], source, outcome, residuals)
        self._started: int | None = None    # the first check [ns]: silence is timed from it
        self._last_measurement: int | None = None   # when the latest usable one arrived [ns]
        self._error: str | None = None      # the latest window with data's ERROR, kept

    @property
    def configured(self) -> bool:
        return bool(self.sources)

    # -- input ------------------------------------------------------------------------------
    def add_reference(self, stamp_ns: int) -> None:
        """Record a JointState stamp the solver will solve (before its prediction arrives)."""
        if not self.configured:
            return
        refs = self._references
        if refs and stamp_ns < refs[-1] - RESTART_NS:      # the earlier stamps are another run's
            refs.clear()
            self._predictions.clear()
        if not refs or stamp_ns > refs[-1]:
            refs.append(stamp_ns)
        else:
            i = bisect_left(refs, stamp_ns)
            if refs[i] != stamp_ns:
                refs.insert(i, stamp_ns)
        if len(refs) > REFERENCE_CAPACITY:
            for stamp in refs[:len(refs) - REFERENCE_CAPACITY]:
                self._predictions.pop(stamp, None)
            del refs[:len(refs) - REFERENCE_CAPACITY]

    def add_prediction(self, stamp_ns: int, observables: dict | None) -> None:
        """Record the solver's prediction for a JointState stamp (None: no valid grasp)."""
        if self.configured:
            self.add_reference(stamp_ns)
            self._predictions[stamp_ns] = observables

    def add_measurement(self, source: str, stamp_ns: int, values: tuple) -> None:
        """Queue a measurement: ``source`` 'pose', 'right wrench', 'left wrench' or 'effort'."""
        self.counts[source]['received'] += 1
        self._last_measurement = self.clock()
        self._pending.append((source, stamp_ns, values, self._last_measurement))
        self.resolve()

    def add_joint_state(self, msg, mapping: JointMapping) -> None:
        """Take a JointState the solver solves: its stamp, and its efforts when measured."""
        if not self.configured:
            return
        if mapping.right_joint not in msg.name and mapping.left_joint not in msg.name:
            return                      # another driver's joints: the solver skips them too
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self.add_reference(stamp_ns)
        if self.config.use_effort:
            try:
                _, efforts = effort_sample(msg, mapping)
            except MeasurementRejected as error:
                self.reject('effort', str(error))
                return
            self.add_measurement('effort', stamp_ns, efforts)

    def add_pose(self, msg) -> None:
        """Take a measured object pose (geometry_msgs/PoseStamped)."""
        try:
            stamp_ns, values = pose_sample(msg, self.config)
        except MeasurementRejected as error:
            self.reject('pose', str(error))
            return
        self.add_measurement('pose', stamp_ns, values)

    def add_wrench(self, msg, finger: int) -> None:
        """Take a fingertip's measured wrench (geometry_msgs/WrenchStamped; finger 0 right)."""
        source = f'{SIDES[finger]} wrench'
        try:
            stamp_ns, value = wrench_sample(msg, finger, self.config)
        except MeasurementRejected as error:
            self.reject(source, str(error))
            return
        self.add_measurement(source, stamp_ns, (value,))

    def reject(self, source: str, reason: str) -> None:
        """Count a measurement message that cannot be used."""
        self.counts[source]['received'] += 1
        self.counts[source]['rejected'] += 1
        self.last_rejection = f'{source}: {reason}'

    # -- matching ---------------------------------------------------------------------------
    def resolve(self) -> None:
        """Resolve every measurement whose JointState and prediction are known or overdue."""
        now_ns = self.clock()
        refs, tolerance = self._references, self.config.stamp_tolerance_ns
        newest = refs[-1] if refs else None
        while self._pending:
            source, stamp, values, received = self._pending[0]
            overdue = now_ns - received > MAX_WAIT_NS or len(self._pending) > PENDING_CAPACITY
            if not overdue and (newest is None or newest <= stamp + tolerance):
                break                   # a nearer JointState may still come
            nearest = self._nearest(stamp)
            if nearest is None:
                self._record(source, 'unmatched', None)
            elif nearest in self._predictions:
                self._compare(source, values, self._predictions[nearest])
            elif overdue:
                self._record(source, 'without prediction', None)
            else:
                break                   # the solver's output for it is still on its way
            self._pending.popleft()
        horizon = now_ns - round(self.thresholds.window * 1e9)
        while self._window and self._window[0][0] < horizon:
            self._window.popleft()

    def _nearest(self, stamp: int) -> int | None:
        refs = self._references
        i = bisect_left(refs, stamp)
        candidates = [refs[j] for j in (i - 1, i) if 0 <= j < len(refs)]
        if not candidates:
            return None
        best = min(candidates, key=lambda r: (abs(r - stamp), r))
        return best if abs(best - stamp) <= self.config.stamp_tolerance_ns else None

    def _compare(self, source: str, values: tuple, predicted: dict | None) -> None:
        if predicted is None:
            self._record(source, 'without prediction', None)
            return
        if source == 'pose':
            if 'orientation' not in predicted:
                self._record(source, 'without grasp', None)
                return
            (theta,), (x, y) = predicted['orientation'], predicted['position']
            self._record(source, 'matched', {
                'orientation': float(wrapped(values[0] - theta)),
                'position': math.hypot(values[1] - x, values[2] - y)})
        elif source == 'effort':
            scales, (p_r, p_l) = self.config.effort_scales, predicted['effort']
            self._record(source, 'matched', {'effort': (values[0] / scales[0] - p_r,
                                                        values[1] / scales[1] - p_l)})
        else:
            finger = SIDES.index(source.split()[0])
            self._record(source, 'matched', {'force': values[0] - predicted['force'][finger]})

    def _record(self, source: str, outcome: str, residuals: dict | None) -> None:
        self.counts[source][outcome] += 1
        self._window.append((self.clock(), source, outcome, residuals))

    # -- the status -------------------------------------------------------------------------
    def check(self, ctx: EvaluationContext | None = None) -> CheckReport:
        """Return the ``model residual`` report (a StatusCheck's ``run``)."""
        report = CheckReport()
        if not self.configured:
            report.summary(OK, 'no measurement topics: nothing to compare the model with (set '
                               'pose_topic, right_wrench_topic, left_wrench_topic or use_effort)')
            report.add('measurements', 'none')
            return report
        self.resolve()
        window = self.thresholds.window
        by_kind: dict[str, list[float]] = {}
        outcomes = dict.fromkeys(OUTCOMES, 0)
        for _, _, outcome, residuals in self._window:
            outcomes[outcome] += 1
            for kind, value in (residuals or {}).items():
                by_kind.setdefault(kind, []).extend(
                    value if isinstance(value, tuple) else (value,))
        problems, fine = [], []
        for kind, values in by_kind.items():
            label, factor, unit = SHOWN[kind]
            stats = residual_statistics(values)
            warn, error = self.thresholds.limits(kind)
            rms = stats.rms
            level = ERROR if rms > error else (WARN if rms > warn else OK)
            text = f'{label} {rms * factor:.3g} {unit} RMS'
            if level == OK:
                fine.append(text)
            else:
                limit = error if level == ERROR else warn
                name = 'ERROR' if level == ERROR else 'WARN'
                problems.append((level, f'{text} ({name} above {limit * factor:.3g} {unit})'))
            report.add(f'{label} RMS [{unit}]', rms * factor)
            report.add(f'{label} max [{unit}]', stats.max_abs * factor)
            if kind != 'position':
                report.add(f'{label} mean [{unit}]', stats.bias * factor)
            report.add(f'{label} samples', stats.count)
        now = self.clock()
        if self._started is None:
            self._started = now
        if problems:
            level = worst(*(level for level, _ in problems))
            message = ('; '.join(text for lv, text in problems if lv == level)
                       + f' over the last {window:g} s')
            self._error = message if level == ERROR else None
            report.summary(level, message)
        elif fine:
            self._error = None
            report.summary(OK, f"{', '.join(fine)} over the last {window:g} s")
        else:
            self._quiet_summary(report, outcomes, now)
        report.add('measurements', self.config.describe())
        report.add('stamp tolerance [s]', self.config.stamp_tolerance_ns / 1e9)
        report.add('window [s]', window)
        for source in self.sources:
            for key, count in self.counts[source].items():
                report.add(f'{source} {key}', count)
        if self.last_rejection:
            report.add('last rejection', self.last_rejection)
        return report

    def _quiet_summary(self, report: CheckReport, outcomes: dict, now: int) -> None:
        """Summarise a window without compared measurements: silence is never OK."""
        window = self.thresholds.window
        last = self._last_measurement
        silent = (now - (self._started if last is None else last)) / 1e9
        quiet = (f'no measurement yet ({silent:.1f} s)' if last is None
                 else f'no measurement for {silent:.1f} s')
        if self._error is not None:         # only a window with data clears an ERROR
            since = f': {quiet}' if silent > window else ''
            report.summary(ERROR, f'{self._error} (the latest window with data; nothing compared '
                                  f'since{since})')
        elif last is None or silent > window:
            reason = f'; last rejection: {self.last_rejection}' if self.last_rejection else ''
            report.summary(STALE, f'{quiet} ({self.config.describe()}){reason}')
        elif outcomes['unmatched']:
            report.summary(WARN, f"{outcomes['unmatched']} measurement(s) in the last "
                                 f'{window:g} s with no JointState within '
                                 f'{self.config.stamp_tolerance_ns / 1e6:g} ms of their stamps')
        elif outcomes['without grasp'] or outcomes['without prediction']:
            report.summary(OK, f'no grasp to compare with in the last {window:g} s')
        else:
            report.summary(OK, "measurements waiting for their JointStates' outputs "
                               f'({self.config.describe()})')
