# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The statuses of this issue, node-free: the energy well and the solver's input health.

``energy_well_status(gripper, state, counters, thresholds, name, hardware_id)`` and
``solver_status_message(...)`` build the same messages the nodes publish, for offline use.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from softfinger_ros.core.energy_well import energy_well
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic.message_conversion import ns_to_stamp
from softfinger_ros.logic.publisher_sources import SWITCHES_KEY
from softfinger_ros.logic.solver_pipeline import COUNTER_KEYS, InputCase, SolverPipeline
from softfinger_ros.logic.status_reporting import (CheckReport, ERROR, EvaluationContext,
                                                   make_status, OK, silence_text, STALE, WARN)


ENERGY_WELL_STATUS_NAME = 'energy well'
SOLVER_STATUS_NAME = 'solver'
LAST_CASE = 'last input case'
LAST_STAMP = 'last input stamp [s]'
LAST_REASON = 'last problem'
MODEL_KEY = 'model'
STATUS_MIN_INTERVAL = 0.05   # [s] solver_status: a case change at once, but at most at 20 Hz
STATE_STAMP_KEY = 'state stamp [s]'   # header.stamp of the evaluated solver state


@dataclass(frozen=True)
class EnergyWellThresholds:
    """
    WARN limits of the energy-well status (ERROR is reserved for no minimum / outside the model).

    ``depth_margin_ratio``: WARN when a - d < ratio * a for a fingertip (default 0.25: the paper's
    swing compresses the fingertips to at most 0.36 a, so WARN means well beyond the paper's
    regime, with a quarter of the radius left before the model breaks).
    ``tilt_margin`` [rad]: WARN when a face's tilt is within this of the limit
    atan((a-d)/sqrt(2ad-d^2)) (default 0.1 rad ~ 6 deg; the paper's swing keeps >= 0.24 rad).
    ``rotational_stiffness`` [N m/rad]: WARN below this; 0 (default) disables it because the
    stiffness scales with d^3 and a sensible floor depends on the object and task.
    """

    depth_margin_ratio: float = 0.25
    tilt_margin: float = 0.1
    rotational_stiffness: float = 0.0


def _stamp_seconds(stamp_ns: int | None) -> str:
    return ('none' if stamp_ns is None
            else f'{stamp_ns // 1_000_000_000}.{stamp_ns % 1_000_000_000:09d}')


# an open, idle gripper is normal (OK); a grasp lost without a minimum or outside the model is not
_NO_GRASP_LEVELS = {GraspStatus.NO_CONTACT: OK, GraspStatus.NO_MINIMUM: ERROR,
                    GraspStatus.OUT_OF_DOMAIN: ERROR}


def grasp_report(state: GraspState | None, stamp_ns: int | None,
                 messages: Mapping[GraspStatus, str]) -> tuple[CheckReport, bool]:
    """
    Return the start of the report of every task that evaluates a solver state.

    STALE without one; OK for open fingers (no grasp, nothing to evaluate, not a warning), ERROR
    without a minimum or outside the model (``messages[status]``); then the values
    ``grasp status`` and ``state stamp [s]``. True when the state is a valid grasp, i.e. the
    task's own thresholds apply.
    """
    report = CheckReport()
    if state is None:
        return report.summary(STALE, 'no solver output yet'), False
    if state.status in _NO_GRASP_LEVELS:
        report.summary(_NO_GRASP_LEVELS[state.status], messages[state.status])
    report.add('grasp status', state.status.value)
    report.add(STATE_STAMP_KEY, _stamp_seconds(stamp_ns))
    return report, state.valid


_WELL_MESSAGES = {
    GraspStatus.NO_CONTACT: 'no contact: fingers open, nothing grasped',
    GraspStatus.NO_MINIMUM: 'no local minimum: the object is squeezed out of the grasp',
    GraspStatus.OUT_OF_DOMAIN: "a fingertip is outside the model's validity domain"}


def energy_well_report(gripper: TwoFingerGripper, state: GraspState | None,
                       counters: dict | None = None,
                       thresholds: EnergyWellThresholds = EnergyWellThresholds(),
                       stamp_ns: int | None = None) -> CheckReport:
    """
    Return the energy-well report of ``state``.

    See the module doc of energy_well and docs/stability.md (Diagnostics).
    """
    report, valid = grasp_report(state, stamp_ns, _WELL_MESSAGES)
    if state is not None:
        well = energy_well(gripper, state)
        if valid and not well.minimum_exists:
            report.summary(ERROR, 'the energy Hessian is not positive definite: no strict minimum')
        elif valid:
            a = gripper.fingertip.radius
            if well.depth_margin < thresholds.depth_margin_ratio * a:
                report.summary(WARN, f'fingertip compressed close to its radius '
                                     f'(depth margin {well.depth_margin * 1e3:.3g} mm)')
            if well.tilt_margin < thresholds.tilt_margin:
                report.summary(WARN, f"face tilt close to the model's limit "
                                     f'(tilt margin {well.tilt_margin:.3g} rad)')
            if well.rotational_stiffness < thresholds.rotational_stiffness:
                report.summary(WARN, f'low rotational stiffness '
                                     f'({well.rotational_stiffness:.3g} N m/rad)')
            report.summary(OK, 'stable local minimum')
        h = well.hessian
        report.add('minimum exists', well.minimum_exists)
        report.add('theta_r [rad]', float(state.theta_r))
        report.add('theta_l [rad]', float(state.theta_l))
        report.add('theta_obj [rad]', float(state.theta_obj))
        report.add('d_r [m]', float(state.d_r))
        report.add('d_l [m]', float(state.d_l))
        report.add('energy [J]', float(state.energy))
        report.add('hessian d_r d_r [N/m]', float(h[0, 0]))
        report.add('hessian d_r theta_obj [N/rad]', float(h[0, 1]))
        report.add('hessian theta_obj theta_obj [N m/rad^2]', float(h[1, 1]))
        report.add('hessian eigenvalue min [SI]', well.eigenvalues[0])
        report.add('hessian eigenvalue max [SI]', well.eigenvalues[1])
        report.add('normal stiffness [N/m]', well.normal_stiffness)
        report.add('rotational stiffness [N m/rad]', well.rotational_stiffness)
        report.add('depth margin right [m]', well.depth_margin_r)
        report.add('depth margin left [m]', well.depth_margin_l)
        report.add('tilt margin right [rad]', well.tilt_margin_r)
        report.add('tilt margin left [rad]', well.tilt_margin_l)
    for key, value in (counters or {}).items():
        report.add(f'solver {key}', value)
    return report


def energy_well_status(gripper: TwoFingerGripper, state: GraspState | None, counters: dict | None,
                       thresholds: EnergyWellThresholds, name: str, hardware_id: str,
                       stamp_ns: int | None = None):
    """
    Return the DiagnosticStatus ``name`` for ``state``.

    ``name`` is e.g. ``"stability_node: energy well"``.
    """
    return make_status(name, hardware_id,
                       energy_well_report(gripper, state, counters, thresholds, stamp_ns))


def _solver_level(case: InputCase | None) -> tuple[bytes, str]:
    if case is None:
        return OK, 'waiting for input'
    if case.rejected:
        return ERROR, f'input rejected: {case.value}'
    if case is InputCase.NON_FINITE_OUTPUT:
        return ERROR, f'nothing published: {case.value}'
    if case.problem:
        return WARN, f'no valid grasp: {case.value}'
    return OK, case.value


def solver_status_message(pipeline: SolverPipeline, name: str, hardware_id: str,
                          stamp_ns: int, extra: Sequence[tuple[str, Any]] = (),
                          warning: str = '') -> DiagnosticArray:
    """
    Return the solver's own status (topic ``solver_status``).

    It holds the last case, the counters and the model signature, then the ``extra`` values
    (the model's parameters, the finger joints' publishers); a ``warning`` raises it to WARN.
    """
    report = CheckReport()
    report.summary(*_solver_level(pipeline.last_case))
    if warning:
        report.summary(WARN, warning)
    report.add(LAST_CASE, pipeline.last_case.name if pipeline.last_case else 'none')
    report.add(LAST_STAMP, _stamp_seconds(pipeline.last_stamp_ns))
    for key in COUNTER_KEYS:
        report.add(key, pipeline.counters[key])
    report.add(LAST_REASON, pipeline.last_reason or 'none')
    report.add(MODEL_KEY, pipeline.signature)
    for key, value in extra:
        report.add(key, value)
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.status = [make_status(name, hardware_id, report)]
    return msg


def parse_stamp(text: str) -> int | None:
    if text in ('', 'none'):
        return None
    sec, _, frac = text.partition('.')
    return int(sec) * 1_000_000_000 + int((frac + '000000000')[:9])


def solver_counters(solver: dict[str, str]) -> dict[str, int]:
    """Return the counters out of the solver status values (missing ones are absent)."""
    return {key: int(solver[key]) for key in COUNTER_KEYS if key in solver}


class SolverStatusCheck:
    """
    The stability node's view of the solver.

    Its counters and input health, and whether both nodes use the same model. WARN when an input
    problem or a restart happened since the last evaluation even if the last input was fine.
    """

    def __init__(self, signature: str):
        self.signature = signature
        self._previous: dict[str, int] = {}
        self._switches: str | None = None     # the solver's count of source switches

    def __call__(self, ctx: EvaluationContext) -> CheckReport:
        solver = ctx.solver
        report = CheckReport()
        if not solver:
            return report.summary(STALE, 'no solver status received yet')
        counters = solver_counters(solver)
        case_name = solver.get(LAST_CASE, 'none')
        case = InputCase[case_name] if case_name in InputCase.__members__ else None
        report.summary(*_solver_level(case))
        new = {k: counters.get(k, 0) - self._previous.get(k, 0) for k in counters}
        for c in InputCase:
            if c.problem and new.get(c.value, 0) > 0 and self._previous:
                report.summary(
                    WARN, f'{new[c.value]} input(s) with {c.value} since the last report')
        if new.get('stamp went backwards', 0) > 0 and self._previous:
            report.summary(WARN, 'tracking restarted: the input stamp went backwards')
        switches = solver.get(SWITCHES_KEY)
        if self._switches is not None and switches != self._switches:
            report.summary(WARN, 'finger joints from more than one publisher: their angles '
                                 'jumped between sources since the last report')
        self._switches = switches
        matches = solver.get(MODEL_KEY) == self.signature
        if not matches:
            report.summary(ERROR, 'the solver uses different model parameters than this node')
        self._previous = counters
        report.add(LAST_CASE, case_name)
        report.add(LAST_STAMP, solver.get(LAST_STAMP, 'none'))
        for key in COUNTER_KEYS:
            if key in counters:
                report.add(key, counters[key])
        report.add(LAST_REASON, truncate(solver.get(LAST_REASON, 'none')))
        if switches is not None:
            report.add(SWITCHES_KEY, truncate(switches))
        report.add('model matches solver', matches)
        report.add('solver model', solver.get(MODEL_KEY, ''))
        if ctx.stale:
            report.summary(STALE, f'no solver progress {silence_text(ctx.silence)}')
        return report


def energy_well_check(ctx: EvaluationContext) -> CheckReport:
    thresholds = ctx.thresholds or EnergyWellThresholds()
    return energy_well_report(ctx.gripper, ctx.state, solver_counters(ctx.solver), thresholds,
                              ctx.stamp_ns)


__all__ = ['EnergyWellThresholds', 'grasp_report', 'energy_well_report', 'energy_well_status',
           'solver_status_message', 'SolverStatusCheck', 'energy_well_check',
           'parse_stamp', 'solver_counters', 'ENERGY_WELL_STATUS_NAME', 'SOLVER_STATUS_NAME']
