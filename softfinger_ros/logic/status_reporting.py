# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A small, node-free equivalent of diagnostic_updater's useful part (REP-107).

- Levels are the ``DiagnosticStatus`` bytes: OK, WARN, ERROR, STALE.
- A :class:`StatusCheck` is a name, a callable ``run(context) -> CheckReport`` and a minimum
  period: a heavy task is evaluated at most once per ``min_period`` seconds and its last report
  is republished in between. Tasks with ``needs_state`` report STALE (without being called) while
  the context says the solver's output is stale.
- :class:`StatusReporter` turns the reports into ``DiagnosticStatus`` messages named
  ``"<node name>: <task name>"`` with the ``hardware_id``, and adds how long the evaluation took
  (``evaluation time [ms]``) and how old the report is (``report age [s]``).

Adding a status family: write ``def my_task(ctx: EvaluationContext) -> CheckReport`` and
``updater.add(StatusCheck("my family", my_task, min_period=0.5))``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from softfinger_ros.core.text_limits import truncate


OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE
_ORDER = {OK: 0, WARN: 1, ERROR: 2, STALE: 3}
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


def worst(*levels: bytes) -> bytes:
    """
    Return the most severe level.

    STALE counts as the most severe, as in diagnostic_aggregator.
    """
    return max(levels, key=_ORDER.__getitem__)


def format_value(value: Any) -> str:
    """Value strings: floats with repr (exact round trip), bools as true/false."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class CheckReport:
    """Level, summary message and ordered key/value pairs (units in the keys, e.g. ``d_r [m]``)."""

    level: bytes = OK
    message: str = ''
    values: list[tuple[str, str]] = field(default_factory=list)

    def add(self, key: str, value: Any) -> 'CheckReport':
        self.values.append((key, format_value(value)))
        return self

    def summary(self, level: bytes, message: str) -> 'CheckReport':
        """Raise the level to ``level`` if more severe; the most severe message wins."""
        if _ORDER[level] > _ORDER[self.level] or not self.message:
            self.level, self.message = worst(self.level, level), message
        return self


def silence_text(seconds: float) -> str:
    """How long the solver has been silent, for STALE messages: ``yet`` if it never showed life."""
    return 'yet' if math.isinf(seconds) else f'for {seconds:.1f} s'


def make_status(name: str, hardware_id: str, report: CheckReport) -> DiagnosticStatus:
    """
    Return the REP-107 status of ``report``.

    Its message is bounded (:func:`~softfinger_ros.core.text_limits.truncate`).
    """
    return DiagnosticStatus(level=report.level, name=name, message=truncate(report.message),
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in report.values])


@dataclass
class EvaluationContext:
    """
    What every task gets.

    ``state`` is the GraspState the solver published last (None before the first one); ``solver``
    the latest solver status values (key -> string); ``stale`` whether the solver has been silent
    for longer than the timeout; ``extra`` is free for plug-ins.
    """

    gripper: Any
    state: Any = None
    stamp_ns: int | None = None
    solver: dict[str, str] = field(default_factory=dict)
    stale: bool = False
    silence: float = float('inf')     # seconds since the solver last showed life
    thresholds: Any = None
    extra: dict[str, Any] = field(default_factory=dict)


class LateTicks:
    """
    Pass over a tick that comes long after it was due: the node itself was held up.

    A process that was stopped (SIGSTOP, swap, a debugger) runs its timer first on waking, before
    the messages waiting in its queue: judged then, a publisher that never stopped looks silent.
    A tick later than ``allowance`` [s] past its period is passed over, so that the queue is read
    before the next one; never two in a row, so a node that is always late still reports.
    """

    def __init__(self):
        self._last: float | None = None
        self._passed_over = False

    def passes_over(self, now: float, period: float, allowance: float) -> bool:
        """Return whether the tick at ``now`` [s] is to be passed over (``period`` [s])."""
        last, self._last = self._last, now
        if last is not None and now - last - period > allowance and not self._passed_over:
            self._passed_over = True
            return True
        self._passed_over = False
        return False


@dataclass
class StatusCheck:
    name: str
    run: Callable[[EvaluationContext], CheckReport]
    min_period: float = 0.0
    needs_state: bool = True


@dataclass
class _CheckRecord:
    task: StatusCheck
    report: CheckReport | None = None
    evaluated_at: float = -float('inf')
    duration: float = 0.0


class StatusReporter:
    """
    Evaluates tasks (see the module doc).

    ``clock`` returns seconds: monotonic, or the node's clock (which may go back under sim time:
    a rate-limited task is then evaluated again).
    """

    def __init__(self, node_name: str, hardware_id: str, tasks=(),
                 clock: Callable[[], float] = time.monotonic):
        self.node_name = node_name
        self.hardware_id = hardware_id
        self.clock = clock
        self._records: list[_CheckRecord] = []
        for task in tasks:
            self.add(task)

    def add(self, task: StatusCheck) -> None:
        if any(r.task.name == task.name for r in self._records):
            raise ValueError(f'a diagnostic task named {task.name!r} exists already')
        self._records.append(_CheckRecord(task))

    def replace(self, tasks) -> None:
        """
        Swap the tasks of the same names in one step (e.g. after a parameter change).

        Their last reports are dropped, so they are evaluated at the next update.
        """
        new = {task.name: task for task in tasks}
        unknown = set(new) - set(self.task_names)
        if unknown:
            raise KeyError(f'no diagnostic tasks named {sorted(unknown)!r}')
        self._records = [_CheckRecord(new[r.task.name]) if r.task.name in new else r
                         for r in self._records]

    @property
    def task_names(self) -> list[str]:
        return [r.task.name for r in self._records]

    def status_name(self, task_name: str) -> str:
        return f'{self.node_name}: {task_name}'

    def evaluate(self, context: EvaluationContext) -> list[DiagnosticStatus]:
        statuses = []
        for record in self._records:
            task = record.task
            now = self.clock()
            if task.needs_state and context.stale:
                report = CheckReport(STALE, f'no solver output {silence_text(context.silence)}')
                record.report, record.evaluated_at, record.duration = None, -float('inf'), 0.0
            else:
                elapsed = now - record.evaluated_at      # < 0: the clock went back (sim time)
                if record.report is None or not 0.0 <= elapsed < task.min_period:
                    start = time.perf_counter()
                    try:
                        record.report = task.run(context)
                    except Exception as error:   # a broken plug-in must not stop the others
                        record.report = CheckReport(ERROR, f'evaluation failed: {error!r}')
                    record.duration = time.perf_counter() - start
                    record.evaluated_at = now
                report = CheckReport(record.report.level, record.report.message,
                                     list(record.report.values))
                report.add('evaluation time [ms]', round(record.duration * 1e3, 3))
                report.add('report age [s]', round(now - record.evaluated_at, 3))
            statuses.append(make_status(self.status_name(task.name), self.hardware_id, report))
        return statuses
