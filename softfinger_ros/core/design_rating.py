# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
One gripper design rated over a task: the metrics of a row of ``softfinger design``.

A design is a gripper (Inoue & Hirai's fingertip, fingers and object, eqs. 1-28) with the
stability library's parameters (Cutkosky & Wright, Watanabe). A task is a path of finger angles
that the quasi-static solver tracks (Sec. V-A); its *rated* states are those in which the object
is held for the task (docs/design.md, "Tasks"), and every ``min_*`` metric is the worst over them
(I_f over the task's :func:`key_states` only):

- ``swing``: the paper's swing (Figs. 9-10), one swing at 2 deg steps of the fingers; rated from
  the end of the close (phase 1), i.e. the grasp the swing starts from, through phases 2-3;
- ``grasp`` at a force: the planner's grasp from open fingers to that normal force, then the
  object turned to both ends of its reachable orientation range; rated at the force;
- a joint path (a recorded bag): its states in contact.

Rated states are at least 2 deg of joint motion apart (``TASK_STEP``; the ends of each part are
always rated).

Everything is deterministic and depends on nothing but the design and the task, so a row is the
same bit for bit wherever and in whatever batch it is computed. ROS-free; SI units.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
import math
import time
from typing import Sequence

import numpy as np
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         TwoFingerGripper)
from softfinger_ros.core.joint_statics import joint_torques
from softfinger_ros.core.orientation_planner import OrientationPlanner, PlanRefused
from softfinger_ros.core.stability.grasp import (evaluate_manipulability, evaluate_slip_roll,
                                                 evaluate_wrench, StabilityParams)
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.core.text_limits import truncate


TASK_STEP = math.radians(2.0)          # [rad] finger motion between two rated states
SWING_RATE = 10.0                      # [Hz] the swing's samples: 2 deg steps at 20 deg/s
CLOSE_SCAN_STEP = math.radians(0.5)    # [rad] scan of the symmetric close (max_grasp_force)
CLOSE_TOLERANCE = 1e-10                # [rad] bisection of the close's last usable angle

# metric name -> unit, in the order of the CSV's columns
METRIC_UNITS = {
    'reachable_orientation_range': 'rad',
    'max_grasp_force': 'N',
    'min_rotational_stiffness': 'N m/rad',
    'min_slip_margin': '1',
    'min_roll_margin': '1',
    'min_manipulability': '1',
    'min_generable_wrench': 'N',
    'peak_joint_torque': 'N m',
}
METRICS = tuple(METRIC_UNITS)
LOWER_IS_BETTER = frozenset({'peak_joint_torque'})   # the others: higher is better


class TaskKind(StrEnum):
    """What a task rates: the paper's swing, one grasp at a force, or a recorded joint path."""

    SWING = 'swing'
    GRASP = 'grasp'
    PATH = 'path'


@dataclass(frozen=True)
class Task:
    """
    What a design is rated on: ``kind`` 'swing', 'grasp' (at ``force`` [N]) or 'path'.

    ``path`` holds the (theta_r, theta_l) [rad] samples of a recorded joint path (kind 'path').
    """

    kind: TaskKind
    force: float | None = None
    path: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, 'kind', TaskKind(self.kind))
        except (ValueError, TypeError):
            raise ValueError(f"task must be 'swing', 'grasp' or 'path', got {self.kind!r}"
                             ) from None
        if self.kind == 'grasp' and not (self.force is not None and math.isfinite(self.force)
                                         and self.force > 0.0):
            raise ValueError(f'the grasp force must be a finite force > 0 N, got {self.force!r}')
        if self.kind == 'path' and not self.path:
            raise ValueError('the joint path has no samples')


@dataclass(frozen=True)
class Design:
    """A gripper and its stability parameters (the core objects of one row)."""

    gripper: TwoFingerGripper
    stability: StabilityParams


@dataclass(frozen=True)
class DesignResult:
    """
    The row of one design: ``metrics`` (name -> value in METRIC_UNITS; NaN where undefined).

    ``clear_when_open``: the object fits between the open (parallel) fingers without touching
    them, i.e. the solver finds no contact at theta_r = theta_l = 0 (2a + W_obj <= W_fi).
    ``valid``: every rated state of the task is a valid grasp (docs/model.md, the status table);
    otherwise ``reason`` says why not and the task's ``min_*`` and peak metrics are NaN.
    ``rated_states``: how many states the task's metrics are the worst over.
    ``elapsed`` [s] is how long the evaluation took (not part of the row).
    """

    metrics: dict[str, float]
    clear_when_open: bool
    valid: bool
    reason: str
    rated_states: int
    elapsed: float = 0.0


def _one_line(text: str) -> str:
    """Return ``text`` on one line (a CSV cell), bounded as every reason is."""
    return truncate(' '.join(text.split()))


def _tracked(gripper: TwoFingerGripper, angles) -> list[GraspState]:
    solver = QuasiStaticSolver(gripper)
    return [solver.solve(float(theta_r), float(theta_l)) for theta_r, theta_l in angles]


def _swing_states(gripper: TwoFingerGripper) -> list[GraspState]:
    """Return the rated states of the swing: from the end of phase 1 through phases 2-3."""
    sequence = swing_sequence(rate_hz=SWING_RATE, swings=1)
    states = _tracked(gripper, zip(sequence.theta_r, sequence.theta_l))
    start = int(np.flatnonzero(np.asarray(sequence.phase) == 1)[-1])
    return states[start:]


def _thinned(states: Sequence[GraspState]) -> list[GraspState]:
    """Return the first state, each next one >= TASK_STEP of joint motion on, and the last."""
    kept: list[GraspState] = []
    for state in states:
        if not kept or max(abs(state.theta_r - kept[-1].theta_r),
                           abs(state.theta_l - kept[-1].theta_l)) >= TASK_STEP:
            kept.append(state)
    if states and kept[-1] is not states[-1]:
        kept.append(states[-1])
    return kept


def _path_states(gripper: TwoFingerGripper, path) -> list[GraspState]:
    """Return the states of a joint path in contact, thinned to TASK_STEP (:func:`_thinned`)."""
    return _thinned([state for state in _tracked(gripper, path) if state.in_contact])


def _grasp_states(gripper: TwoFingerGripper, force: float
                  ) -> tuple[list[GraspState], tuple[float, float]]:
    """
    Return the planner's grasp at ``force`` and the object turned to both reachable ends.

    As (rated states, (low, high) theta_obj [rad]); PlanRefused if the planner refuses.
    """
    planner = OrientationPlanner(gripper)
    grasp = planner.plan(0.0, 0.0, None, force).final
    q, seed = (grasp.theta_r, grasp.theta_l), grasp.theta_obj
    low, high = planner.reachable_orientations(q[0], q[1], None, theta_obj_seed=seed)
    to_low = planner.plan(q[0], q[1], low, None, theta_obj_seed=seed)
    end = to_low.final
    to_high = planner.plan(end.theta_r, end.theta_l, high, None, theta_obj_seed=end.theta_obj)
    return [grasp, *_thinned(to_low.states[1:]), *_thinned(to_high.states[1:])], (low, high)


def _usable(state: GraspState) -> bool:
    """Return whether ``state`` is a valid grasp in an energy well (as the planner requires)."""
    return (state.status is GraspStatus.OK and state.rotational_stiffness > 0.0
            and state.force_r > 0.0)


def max_grasp_force(gripper: TwoFingerGripper) -> float:
    """
    Return the largest normal force [N] of a symmetric close inside the validity domain.

    Both fingers close by the same angle c from parallel (theta_obj = 0); the force grows with c
    until d reaches a or the face tilt its limit (docs/model.md, "Validity domain") or the energy
    well is lost. The last usable c is found by a tracked scan and bisection to CLOSE_TOLERANCE.
    The path does not depend on E (eq. 27 is E times a function of the geometry), so the force
    scales with E. NaN if no usable grasp follows the first touch.
    """
    length, gap = gripper.finger_length, gripper.finger_spacing - gripper.contact_span
    touch = 0.0 if gap < 0.0 else math.asin(min(1.0, 0.5 * gap / length))
    solver = QuasiStaticSolver(gripper)
    good: GraspState | None = None
    angle = touch
    while angle < 0.5 * math.pi:
        angle = min(angle + CLOSE_SCAN_STEP, 0.5 * math.pi)
        state = solver.solve(angle, angle)
        if not _usable(state):
            break
        good = state
    else:
        return good.force_r if good is not None else math.nan
    if good is None:
        return math.nan
    low, high = good.theta_r, angle
    while high - low > CLOSE_TOLERANCE:
        middle = 0.5 * (low + high)
        solver.track_from(good.theta_obj)
        state = solver.solve(middle, middle)
        if _usable(state):
            low, good = middle, state
        else:
            high = middle
    return good.force_r


def _failure(states: Sequence[GraspState]) -> str:
    """Why the rated states are not all valid grasps ('' if they are)."""
    if not any(state.in_contact for state in states):
        return 'no contact: the fingertips never touch the object along the task'
    for state in states:
        if state.status is not GraspStatus.OK:
            return (f'{state.status.value} at theta_r = {math.degrees(state.theta_r):.3f} deg, '
                    f'theta_l = {math.degrees(state.theta_l):.3f} deg: the task drops the grasp')
    return ''


def key_states(states: Sequence[GraspState]) -> list[GraspState]:
    """
    Return the rated states where the task needs I_f: the largest force and both ends of theta_obj.

    The grasp the swing starts from and its two extremes; the grasp and both reachable ends.
    I_f (a 6-D hull, 5-40 ms) is evaluated there only: along the swing its minimum is at an
    extreme (docs/design.md, "Metrics").
    """
    picks = (max(range(len(states)), key=lambda i: states[i].force_r),
             min(range(len(states)), key=lambda i: states[i].theta_obj),
             max(range(len(states)), key=lambda i: states[i].theta_obj))
    return [states[i] for i in sorted(set(picks))]


def _state_metrics(design: Design, states: Sequence[GraspState], metrics) -> dict[str, float]:
    """Return the worst of each selected per-state metric over ``states`` (all valid grasps)."""
    gripper, params = design.gripper, design.stability
    out: dict[str, float] = {}
    if 'min_rotational_stiffness' in metrics:
        out['min_rotational_stiffness'] = min(s.rotational_stiffness for s in states)
    if 'min_slip_margin' in metrics or 'min_roll_margin' in metrics:
        reports = [evaluate_slip_roll(gripper, s, params) for s in states]
        out['min_slip_margin'] = min(r.slip_margin for r in reports)
        out['min_roll_margin'] = min(r.roll_margin for r in reports)
    if 'min_manipulability' in metrics:
        out['min_manipulability'] = min(evaluate_manipulability(gripper, s, params).index
                                        for s in states)
    if 'min_generable_wrench' in metrics:
        out['min_generable_wrench'] = min(evaluate_wrench(gripper, s, params).index
                                          for s in key_states(states))
    if 'peak_joint_torque' in metrics:
        out['peak_joint_torque'] = max(max(abs(t) for t in joint_torques(gripper, s))
                                       for s in states)
    return out


def evaluate_design(design: Design, task: Task, metrics: Sequence[str] = METRICS
                    ) -> DesignResult:
    """
    Return the row of ``design`` on ``task``: the selected ``metrics``, ``valid`` and ``reason``.

    ``reachable_orientation_range`` is high - low of the planner's
    ``reachable_orientations`` from open fingers at the task force (the grasp's force, or the
    largest normal force of the rated states); ``max_grasp_force`` is :func:`max_grasp_force`.
    A design that cannot do the task is a row with a reason, never an exception.
    """
    start = time.perf_counter()
    unknown = [name for name in metrics if name not in METRIC_UNITS]
    if unknown:
        raise ValueError(f"unknown metric {unknown[0]!r} (known: {', '.join(METRICS)})")
    gripper = design.gripper
    values = {name: math.nan for name in metrics}
    clear = not QuasiStaticSolver(gripper).solve(0.0, 0.0).in_contact
    reachable = None
    try:
        if task.kind == 'swing':
            states = _swing_states(gripper)
        elif task.kind == 'grasp':
            states, reachable = _grasp_states(gripper, task.force)
        else:
            states = _path_states(gripper, task.path)
        reason = _failure(states)
    except PlanRefused as refused:
        states, reason = [], f'the planner cannot grasp at {task.force:g} N: {refused.reason}'
    try:
        if 'max_grasp_force' in metrics:
            values['max_grasp_force'] = max_grasp_force(gripper)
        if not reason:
            values.update(_state_metrics(design, states, metrics))
            if 'reachable_orientation_range' in metrics:
                values['reachable_orientation_range'] = _reachable_range(gripper, states,
                                                                         reachable)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:   # one design only
        values = {name: math.nan for name in metrics}
        reason = f'evaluation failed: {type(exc).__name__}: {exc}'
    return DesignResult(values, clear, not reason, _one_line(reason), len(states),
                        time.perf_counter() - start)


def _reachable_range(gripper: TwoFingerGripper, states, reachable) -> float:
    """Return high - low [rad] of the reachable orientations at the task force (NaN: refused)."""
    if reachable is None:
        force = max(s.force_r for s in states)
        try:
            reachable = OrientationPlanner(gripper).reachable_orientations(0.0, 0.0, force)
        except PlanRefused:
            return math.nan
    return reachable[1] - reachable[0]


def evaluate_batch(designs: Sequence[Design], task: Task, metrics: Sequence[str] = METRICS
                   ) -> list[DesignResult]:
    """Return :func:`evaluate_design` of every design, in order (one task of a sweep)."""
    return [evaluate_design(design, task, metrics) for design in designs]
