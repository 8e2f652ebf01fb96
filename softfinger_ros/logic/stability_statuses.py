# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The four stability-index statuses (issue 5), node-free.

They are contact stiffness, slip/roll, manipulability and generable wrench. Each is a
:class:`~.status_reporting.StatusCheck` whose ``run(ctx)`` calls the stability library for
``ctx.state`` (the state the solver published; never a re-solve) and translates the report into
REP-107 key/value strings with units in the keys. stability_node and the offline processing build
the same tasks from the same parameter values::

    # values: dict of parameter_specs.STABILITY_PARAMETERS
    tasks = stability_family_checks(values)
    updater = StatusReporter(node_name, hardware_id, tasks, clock=...)

The generable wrench (I_f, a convex hull in 6-D: ~4 ms on firm asymmetric grasps, up to ~0.1 s
on light-contact and symmetric states, docs/benchmarks.md) is rate-limited by
``min_period = wrench_period``; between evaluations the updater republishes its last report
with ``report age [s]``. Every report also carries the library's own ``elapsed`` as
``INDEX_TIME_KEY`` (wall clock: leave it out where the output must be deterministic, as offline
processing does with ``evaluation time [ms]``). Levels and thresholds: docs/stability.md
(Diagnostics).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable, Mapping

import numpy as np
from softfinger_ros.core.gripper import GraspState, GraspStatus, TwoFingerGripper
from softfinger_ros.core.stability import (evaluate_manipulability, evaluate_slip_roll,
                                           evaluate_stiffness, evaluate_wrench, Family,
                                           FingerStiffness, StabilityParams)
from softfinger_ros.core.stability.grasp_stiffness import TANGENTIAL_MODEL
from softfinger_ros.logic.solver_statuses import grasp_report
from softfinger_ros.logic.status_reporting import (CheckReport, ERROR, EvaluationContext, OK,
                                                   StatusCheck, WARN)


CONTACT_STIFFNESS = Family.STIFFNESS.value
SLIP_ROLL = Family.SLIP_ROLL.value
MANIPULABILITY = Family.MANIPULABILITY.value
GENERABLE_WRENCH = Family.WRENCH.value
FAMILY_STATUS_NAMES = (CONTACT_STIFFNESS, SLIP_ROLL, MANIPULABILITY, GENERABLE_WRENCH)
INDEX_TIME_KEY = 'index computation time [ms]'   # the library's own ``elapsed`` (wall clock)


@dataclass(frozen=True)
class FamilyThresholds:
    """
    WARN limits of the four statuses (ERROR limits are physical: margin < 1, not PD, no closure).

    ``slip_margin`` [1] (2.0): safety factor on the shearing-model friction; tau_slip is a
    material constant known to a factor of about 2 (Cutkosky Sec. 4.3.5 uses 4.0e4 and 1.5e4 Pa
    for two surfaces), and gripper-force sizing rules use a safety factor of 2.
    ``roll_margin`` [1] (1.5): the roll limit f_n a_c / 4 is the linear-pressure kern of the
    circular patch; 1.5 allows for its pressure distribution not being linear. The paper's swing
    keeps >= 1.55 at its +-20 deg extremes, so it reads OK.
    ``manipulability`` [1] (0.25): I_m (eq. 21) is the slowest weighted object speed per unit
    weighted fingertip speed; the paper's gripper gives 0.526-0.530 over its swing, so below 0.25
    the worst direction needs more than twice the paper's fingertip speed.
    ``wrench_load_ratio`` [1] (1.0): WARN when I_f (eq. 35) < ratio * (m |g| + |F_ext|): some
    direction of a load of the object's weight plus the external force bound could not be
    balanced by the contacts at their present normal forces. 0 disables it.
    """

    slip_margin: float = 2.0
    roll_margin: float = 1.5
    manipulability: float = 0.25
    wrench_load_ratio: float = 1.0


@dataclass(frozen=True)
class FamilyConfig:
    """Everything the four tasks need besides the gripper and the state."""

    params: StabilityParams = StabilityParams()
    thresholds: FamilyThresholds = FamilyThresholds()
    wrench_period: float = 0.5

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> FamilyConfig:
        """
        Return the config of the four tasks from parameter values.

        The values are named as in ``parameter_specs.STABILITY_PARAMETERS``; ValueError with a
        reason for anything the library or the mapping rejects.
        """
        for name in ('tangential_segments', 'moment_segments'):
            if isinstance(values[name], bool) or not isinstance(values[name], int):
                raise ValueError(f'{name} must be an integer, got {values[name]!r}')
        params = StabilityParams(
            object_mass=float(values['object_mass']),
            gravity=_vector(values, 'gravity', 'm/s^2'),
            external_wrench=(_vector(values, 'external_force', 'N')
                             + _vector(values, 'external_torque', 'N m')),
            tau_slip=float(values['tau_slip']),
            roughness_shear_product=float(values['roughness_shear_product']),
            torsion_shape_constant=float(values['torsion_shape_constant']),
            tangential_segments=values['tangential_segments'],
            moment_segments=values['moment_segments'],
            finger_stiffness=FingerStiffness(float(values['finger_stiffness_a']),
                                             float(values['finger_stiffness_b']),
                                             float(values['finger_stiffness_alpha'])),
            tangential_stiffness_ratio=float(values['tangential_stiffness_ratio']))
        thresholds = FamilyThresholds(float(values['warn_slip_margin']),
                                      float(values['warn_roll_margin']),
                                      float(values['warn_manipulability']),
                                      float(values['warn_wrench_load_ratio']))
        period = float(values['wrench_period'])
        if not period >= 0.0:
            raise ValueError(f'wrench_period must be >= 0 [s], got {period!r}')
        return cls(params, thresholds, period)


def _vector(values: Mapping[str, Any], name: str, unit: str) -> tuple[float, float, float]:
    vector = [float(v) for v in values[name]]
    if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
        raise ValueError(
            f'{name} must have 3 finite elements [{unit}], got {list(values[name])!r}')
    return vector[0], vector[1], vector[2]


_FAMILY_MESSAGES = {
    GraspStatus.NO_CONTACT: 'no contact: nothing grasped',
    GraspStatus.NO_MINIMUM: 'no local minimum: no grasp to evaluate',
    GraspStatus.OUT_OF_DOMAIN: "a fingertip is outside the model's validity domain: "
                               'the indices do not hold'}


def _start(state: GraspState | None, stamp_ns: int | None) -> tuple[CheckReport, bool]:
    """Return the report's level for the grasp's status; True if the family's thresholds apply."""
    return grasp_report(state, stamp_ns, _FAMILY_MESSAGES)


def _pair(report: CheckReport, key: str, unit: str, values: tuple[float, float]) -> None:
    report.add(f'{key} right [{unit}]', float(values[0]))
    report.add(f'{key} left [{unit}]', float(values[1]))


def stiffness_report(gripper: TwoFingerGripper, state: GraspState | None,
                     config: FamilyConfig = FamilyConfig(), stamp_ns: int | None = None
                     ) -> CheckReport:
    """
    Return the contact-stiffness report: the Hessian of the grasp's total potential.

    The potential is eq. 27 with the fingers in series and the tangential model; ERROR if its
    Hessian is not positive definite. The ``energy`` keys are eq. 27's own (x, gamma) block,
    whose Schur complement is the energy rotational stiffness.
    """
    report, applies = _start(state, stamp_ns)
    if state is None:
        return report
    result = evaluate_stiffness(gripper, state, config.params)
    k = live = result.stiffness
    if applies and not k.stable:
        report.summary(ERROR, 'grasp stiffness not positive definite: the grasp is unstable')
    elif applies:
        report.summary(OK, 'stable: grasp stiffness positive definite')
    report.add('stable', bool(k is not None and k.stable))
    m = k.matrix if k is not None else [[math.nan] * 3] * 3
    report.add('stiffness x x [N/m]', float(m[0][0]))
    report.add('stiffness y y [N/m]', float(m[1][1]))
    report.add('stiffness gamma gamma [N m/rad]', float(m[2][2]))
    report.add('stiffness x y [N/m]', float(m[0][1]))
    report.add('stiffness x gamma [N/rad]', float(m[0][2]))
    report.add('stiffness y gamma [N/rad]', float(m[1][2]))
    eig = k.eigenvalues if k is not None else [math.nan] * 3
    report.add('stiffness eigenvalue min [SI]', float(eig[0]))
    report.add('stiffness eigenvalue max [SI]', float(eig[-1]))
    report.add('grasp hessian eigenvalue min [SI]',
               float(np.linalg.eigvalsh(k.hessian)[0]) if k is not None else math.nan)
    block = live.energy_block if live is not None else [[math.nan] * 2] * 2
    report.add('energy stiffness x x [N/m]', float(block[0][0]))
    report.add('energy stiffness x gamma [N/rad]', float(block[0][1]))
    report.add('energy stiffness gamma gamma [N m/rad]', float(block[1][1]))
    report.add('energy rotational stiffness [N m/rad]', float(result.energy_rotational_stiffness))
    _pair(report, 'tangential stiffness', 'N/m',
          live.tangential_stiffness if live is not None else (math.nan, math.nan))
    report.add('tangential model', f'{TANGENTIAL_MODEL}, ratio '
               f'{config.params.tangential_stiffness_ratio:.6g}')
    report.add(INDEX_TIME_KEY, result.elapsed * 1e3)
    return report


def slip_roll_report(gripper: TwoFingerGripper, state: GraspState | None,
                     config: FamilyConfig = FamilyConfig(), stamp_ns: int | None = None
                     ) -> CheckReport:
    """
    Return the slip/roll report: ERROR for a margin below 1, WARN below the thresholds.

    The slip margin is of the shearing model (Cutkosky eq. 2, torsion eq. 15), the roll margin
    of eq. 8's analogue for the circular patch.
    """
    report, applies = _start(state, stamp_ns)
    if state is None:
        return report
    result = evaluate_slip_roll(gripper, state, config.params)
    t = config.thresholds
    if applies:
        if result.slip_margin < 1.0:
            report.summary(
                ERROR, result.reason or f'slips: slip margin {result.slip_margin:.3g} < 1')
        elif result.slip_margin < t.slip_margin:
            report.summary(WARN, f'close to slipping: slip margin {result.slip_margin:.3g} '
                                 f'< {t.slip_margin:g}')
        if result.roll_margin < 1.0:
            report.summary(ERROR, f'rolls: roll margin {result.roll_margin:.3g} < 1')
        elif result.roll_margin < t.roll_margin:
            report.summary(WARN, f'close to rolling: roll margin {result.roll_margin:.3g} '
                                 f'< {t.roll_margin:g}')
        report.summary(OK, 'holds: no slip, no roll')
    report.add('slip margin [1]', float(result.slip_margin))
    report.add('roll margin [1]', float(result.roll_margin))
    _pair(report, 'shear capacity', 'N', result.shear_capacity)
    _pair(report, 'tangential load', 'N', result.tangential_load)
    _pair(report, 'torsion capacity', 'N m', result.torsion_capacity)
    _pair(report, 'torsion load', 'N m', result.torsion_load)
    _pair(report, 'normal force change', 'N', result.normal_force_change)
    _pair(report, 'roll limit', 'N m', result.roll_limit)
    _pair(report, 'bending moment', 'N m', result.bending_moment)
    report.add('reason', result.reason or 'none')
    report.add(INDEX_TIME_KEY, result.elapsed * 1e3)
    return report


def manipulability_report(gripper: TwoFingerGripper, state: GraspState | None,
                          config: FamilyConfig = FamilyConfig(), stamp_ns: int | None = None
                          ) -> CheckReport:
    """Watanabe's I_m (eq. 21): WARN below the threshold."""
    report, applies = _start(state, stamp_ns)
    if state is None:
        return report
    result = evaluate_manipulability(gripper, state, config.params)
    limit = config.thresholds.manipulability
    if applies and result.index < limit:
        report.summary(WARN, f'low manipulability: I_m {result.index:.3g} < {limit:g}')
    elif applies:
        report.summary(OK, 'manipulable')
    report.add('manipulability I_m [1]', float(result.index))
    report.add(INDEX_TIME_KEY, result.elapsed * 1e3)
    return report


def load_force(params: StabilityParams) -> float:
    """Return m |g| + |F_ext| [N]: the load magnitude I_f is compared with."""
    return (params.object_mass * math.hypot(*params.gravity)
            + math.hypot(*params.external_wrench[:3]))


def wrench_report(gripper: TwoFingerGripper, state: GraspState | None,
                  config: FamilyConfig = FamilyConfig(), stamp_ns: int | None = None
                  ) -> CheckReport:
    """Watanabe's I_f (eq. 35 of eq. 32): ERROR without force closure, WARN below the load."""
    report, applies = _start(state, stamp_ns)
    if state is None:
        return report
    result = evaluate_wrench(gripper, state, config.params)
    floor = config.thresholds.wrench_load_ratio * load_force(config.params)
    if applies and not result.force_closure:
        report.summary(ERROR, result.reason or 'no force closure')
    elif applies and result.index < floor:
        report.summary(WARN, f'weak grasp: I_f {result.index:.3g} N < load {floor:.3g} N '
                             'in some direction')
    elif applies:
        report.summary(OK, 'force closure')
    report.add('generable wrench I_f [N]', float(result.index))
    report.add('force closure', bool(result.force_closure))
    report.add('degenerate', bool(result.degenerate))
    report.add('load force [N]', load_force(config.params))
    direction = result.weakest_direction
    report.add('weakest direction (F, T/rho) [1]',
               'none' if direction is None else ' '.join(repr(float(x)) for x in direction))
    report.add('hull points', int(result.hull_points))
    report.add('exact', bool(result.exact))
    report.add('reason', result.reason or 'none')
    report.add(INDEX_TIME_KEY, result.elapsed * 1e3)
    return report


_REPORTS: tuple[tuple[str, Callable[..., CheckReport]], ...] = (
    (CONTACT_STIFFNESS, stiffness_report), (SLIP_ROLL, slip_roll_report),
    (MANIPULABILITY, manipulability_report), (GENERABLE_WRENCH, wrench_report))


def _task(name: str, build: Callable[..., CheckReport], config: FamilyConfig) -> StatusCheck:
    def run(ctx: EvaluationContext) -> CheckReport:
        return build(ctx.gripper, ctx.state, config, ctx.stamp_ns)

    period = config.wrench_period if name == GENERABLE_WRENCH else 0.0
    return StatusCheck(name, run, min_period=period, needs_state=True)


def stability_family_checks(config: FamilyConfig | Mapping[str, Any]) -> list[StatusCheck]:
    """
    Return the four tasks in publishing order, the generable wrench last and rate-limited.

    ``config``: a :class:`FamilyConfig` or the parameter values (see
    :meth:`FamilyConfig.from_values`, which raises ValueError for bad values).
    """
    if not isinstance(config, FamilyConfig):
        config = FamilyConfig.from_values(config)
    return [_task(name, build, config) for name, build in _REPORTS]


__all__ = ['CONTACT_STIFFNESS', 'SLIP_ROLL', 'MANIPULABILITY', 'GENERABLE_WRENCH',
           'FAMILY_STATUS_NAMES', 'INDEX_TIME_KEY', 'FamilyConfig', 'FamilyThresholds',
           'FamilyConfig', 'stiffness_report', 'slip_roll_report',
           'manipulability_report', 'wrench_report', 'load_force', 'stability_family_checks']
