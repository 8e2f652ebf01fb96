# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Node-free input handling of solver_node.

``SolverPipeline.handle(joint_state)`` does everything solver_node does with one message except
publishing and logging: map the driver's joints to the model's closing angles, reject malformed
input, restart tracking when the stamp goes backwards, solve, encode the outputs as CDR bytes
(:mod:`~softfinger_ros.logic.hot_path`), count every case and tell when a new episode of a case
starts (for logging once per episode). It takes the decoded message
(:func:`softfinger_ros.io.cdr.decode_joint_state`, or anything with a JointState's attributes).
``SolverPipeline.handle_run(block)`` does the same for a run of inputs at once (``softfinger
process``); :meth:`SolverPipeline.encode_run` encodes them with the same encoders.

"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import enum
import math

import numpy as np
from softfinger_ros import contract
from softfinger_ros.core.frames import closing_angle, driver_position
from softfinger_ros.core.gripper import (GraspState, GraspStatus, QuasiStaticSolver,
                                         RUN_COLUMNS, TwoFingerGripper)
from softfinger_ros.core.joint_statics import converged_joint_torques, joint_torques
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.io import cdr
from softfinger_ros.logic import hot_path
from softfinger_ros.logic.grasp_state_message import grasp_state_bytes, STATUS_CODES


class InputCase(enum.Enum):
    """What happened to one JointState message (the value is the counter's key)."""

    OK = 'solved ok'
    NO_CONTACT = 'no contact'
    OUT_OF_DOMAIN = 'out of validity domain'
    NO_MINIMUM = 'no local minimum'
    NON_FINITE_OUTPUT = 'non-finite output'
    OTHER_JOINTS = 'other joints only'
    MISSING_JOINT = 'missing finger joint'
    LENGTH_MISMATCH = 'length mismatch'
    DUPLICATE_JOINT = 'duplicate joint name'
    NON_FINITE = 'non-finite angle'
    ANGLE_OUT_OF_RANGE = 'angle out of range'

    @property
    def skipped(self) -> bool:
        """
        Return whether the message is not for this node: it is counted only.

        E.g. the joint states of an arm's joint_state_broadcaster.
        """
        return self is InputCase.OTHER_JOINTS

    @property
    def rejected(self) -> bool:
        """Return whether the message names a finger joint but is malformed: not solved at all."""
        return self in (InputCase.MISSING_JOINT, InputCase.LENGTH_MISMATCH,
                        InputCase.DUPLICATE_JOINT, InputCase.NON_FINITE,
                        InputCase.ANGLE_OUT_OF_RANGE)

    @property
    def solved(self) -> bool:
        """Return whether the solver ran on the message's angles (whatever it found)."""
        return not (self.skipped or self.rejected)

    @property
    def problem(self) -> bool:
        """Anything but a solved, valid grasp, open fingers or a message for other joints."""
        return self not in (InputCase.OK, InputCase.NO_CONTACT, InputCase.OTHER_JOINTS)


# The per-message path compares members by identity (``is``) with these: a dict keyed by an Enum
# calls its Python-level __hash__, and ``.value`` is a Python-level property (``_value_`` is the
# plain attribute behind it).
_OK, _NO_CONTACT, _OUT_OF_DOMAIN = (GraspStatus.OK, GraspStatus.NO_CONTACT,
                                    GraspStatus.OUT_OF_DOMAIN)
_CASE_OK, _CASE_NO_CONTACT = InputCase.OK, InputCase.NO_CONTACT

STAMP_BACKWARDS = 'stamp went backwards'
INPUTS_RECEIVED = 'inputs received'
COUNTER_KEYS = (INPUTS_RECEIVED, *(case.value for case in InputCase), STAMP_BACKWARDS)


def _names_preview(names, shown: int = 4) -> str:
    """
    Return the first few of a JointState's names and how many there are.

    The names are not all copied.
    """
    head = ', '.join(repr(str(n)[:40]) for n in names[:shown])
    return f"[{head}{', ...' if len(names) > shown else ''}] ({len(names)} names)"


class _AcceptedNames:
    """
    The finger joints' indices in the last JointState names that passed the checks.

    ``last``: (names, index of the right finger joint, of the left one) of the last JointState
    in which :meth:`JointMapping.angles` found both finger joints, once each. A stream repeats one
    names list (the decoder even returns the same tuple), so its checks are not redone for every
    message. One attribute, replaced whole, so a reader never sees names with other indices.
    """

    __slots__ = ('last',)

    def __init__(self) -> None:
        self.last: tuple = (None, 0, 0)


class InputError(ValueError):
    """A JointState the solver cannot use; ``case`` says why."""

    def __init__(self, case: InputCase, reason: str):
        super().__init__(reason)
        self.case = case


@dataclass(frozen=True)
class JointMapping:
    """
    Driver joint -> model closing angle: ``theta = sign * (position - offset)`` [rad].

    ``offset`` is the driver's position at which the finger is parallel (the model's zero);
    ``sign`` is +1 if the driver's positive direction closes the finger, -1 if it opens it
    (a mirrored mimic joint). A model angle outside [``min_angle``, ``max_angle``] is refused.
    """

    right_joint: str = contract.RIGHT_JOINT
    left_joint: str = contract.LEFT_JOINT
    right_sign: int = 1
    left_sign: int = 1
    right_offset: float = 0.0
    left_offset: float = 0.0
    min_angle: float = -0.5 * math.pi
    max_angle: float = 0.5 * math.pi
    _accepted: _AcceptedNames = field(default_factory=_AcceptedNames, init=False, repr=False,
                                      compare=False)

    def __post_init__(self) -> None:
        for side in ('right', 'left'):
            if getattr(self, f'{side}_sign') not in (1, -1):
                raise ValueError(
                    f"{side}_sign must be 1 or -1, got {getattr(self, f'{side}_sign')!r}")
            offset = getattr(self, f'{side}_offset')
            if not math.isfinite(offset):
                raise ValueError(f'{side}_offset must be finite, got {offset!r}')
            if not getattr(self, f'{side}_joint'):
                raise ValueError(f'{side}_joint must not be empty')
        if self.right_joint == self.left_joint:
            raise ValueError(truncate(f'right_joint and left_joint are both {self.right_joint!r}'))
        if not (-math.pi <= self.min_angle < self.max_angle <= math.pi):
            raise ValueError(f'min_angle < max_angle within [-pi, pi] [rad] required, got '
                             f'{self.min_angle!r} and {self.max_angle!r}')

    def angles(self, msg) -> tuple[float, float]:
        """
        Return (theta_r, theta_l) [rad] from a JointState, or raise InputError.

        This is the single place where a JointState's finger joints are validated.
        """
        names, position = msg.name, msg.position
        accepted, i_r, i_l = self._accepted.last
        if names is accepted or names == accepted:
            # both finger joints, once each (_finger_indices found so for these names)
            if len(position) != len(names):
                raise InputError(InputCase.LENGTH_MISMATCH,
                                 f'JointState has {len(names)} names but '
                                 f'{len(position)} positions')
        else:
            i_r, i_l = self._finger_indices(names, position)
        p_r, p_l = hot_path.as_floats(position[i_r], position[i_l])
        if not (math.isfinite(p_r) and math.isfinite(p_l)):
            raise InputError(InputCase.NON_FINITE,
                             f'non-finite finger position(s): right={p_r}, left={p_l}')
        theta_r = closing_angle(self.right_sign, p_r, self.right_offset)
        theta_l = closing_angle(self.left_sign, p_l, self.left_offset)
        if not (self.min_angle <= theta_r <= self.max_angle
                and self.min_angle <= theta_l <= self.max_angle):
            raise InputError(InputCase.ANGLE_OUT_OF_RANGE,
                             f'closing angle(s) theta_r={theta_r:.6g}, theta_l={theta_l:.6g} rad '
                             f'outside [{self.min_angle:.6g}, {self.max_angle:.6g}] rad')
        return theta_r, theta_l

    def _finger_indices(self, names, position) -> tuple[int, int]:
        """
        Return where the finger joints are in ``names``, or raise InputError.

        The checks run in this order: neither finger joint, lengths, one missing, duplicates.
        Remembers names that pass.
        """
        has_r, has_l = self.right_joint in names, self.left_joint in names
        if not (has_r or has_l):
            raise InputError(InputCase.OTHER_JOINTS, 'names neither finger joint')
        if len(position) != len(names):
            raise InputError(InputCase.LENGTH_MISMATCH,
                             f'JointState has {len(names)} names but {len(position)} positions')
        if not (has_r and has_l):
            missing = self.left_joint if has_r else self.right_joint
            raise InputError(InputCase.MISSING_JOINT, truncate(
                f'JointState lacks finger joint {missing!r} (has {_names_preview(names)})'))
        if len(set(names)) != len(names):
            seen, duplicates = set(), []
            for n in names:
                if n in seen and n not in duplicates:
                    duplicates.append(n)
                seen.add(n)
            raise InputError(InputCase.DUPLICATE_JOINT, truncate(
                f'JointState names {_names_preview(duplicates)} more than once'))
        i_r, i_l = names.index(self.right_joint), names.index(self.left_joint)
        self._accepted.last = (tuple(names), i_r, i_l)
        return i_r, i_l

    def block_angles(self, names, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return (theta_r, theta_l) [rad] of the rows of ``position`` that :meth:`angles` accepts.

        The longest such prefix of the rows of a block of JointStates with ``names`` (one row of
        positions each), computed as :meth:`angles` computes them; empty arrays unless
        ``names`` are those :meth:`angles` accepted last (their checks are done once per
        names list).
        """
        accepted, i_r, i_l = self._accepted.last
        if not (names is accepted or names == accepted) or position.shape[1] != len(names):
            return np.empty(0), np.empty(0)
        p_r, p_l = position[:, i_r], position[:, i_l]
        theta_r = closing_angle(self.right_sign, p_r, self.right_offset)
        theta_l = closing_angle(self.left_sign, p_l, self.left_offset)
        good = (np.isfinite(p_r) & np.isfinite(p_l)
                & (self.min_angle <= theta_r) & (theta_r <= self.max_angle)
                & (self.min_angle <= theta_l) & (theta_l <= self.max_angle))
        count = _leading(good)
        return theta_r[:count], theta_l[:count]

    def positions(self, theta_r: float, theta_l: float) -> list[float]:
        """
        Return the [right, left] driver positions of model closing angles.

        The inverse of :meth:`angles`: ``position = offset + sign * theta``.
        """
        return [driver_position(self.right_sign, float(theta_r), self.right_offset),
                driver_position(self.left_sign, float(theta_l), self.left_offset)]

    def efforts(self, tau_r: float, tau_l: float) -> tuple[float, float]:
        """
        Return the (right, left) driver efforts of model joint torques [N m], closing positive.

        ``effort = sign * tau``: the offset moves positions, not torques (docs/model.md,
        "Joint torques").
        """
        return self.right_sign * float(tau_r), self.left_sign * float(tau_l)


def model_signature(gripper: TwoFingerGripper, mapping: JointMapping) -> str:
    """Return a string equal for two nodes exactly when they use the same model and mapping."""
    tip = gripper.fingertip
    w, h = gripper.object_offset
    return (f'E={tip.young_modulus!r} a={tip.radius!r} L={gripper.finger_length!r} '
            f'W_fi={gripper.finger_spacing!r} W_obj={gripper.object_width!r} w={w!r} h={h!r} '
            f'right={mapping.right_joint}:{mapping.right_sign}:{mapping.right_offset!r} '
            f'left={mapping.left_joint}:{mapping.left_sign}:{mapping.left_offset!r}')


@dataclass(slots=True)
class HandleResult:
    """
    The outcome of one input.

    Its case, the solved state (None if rejected), the CDR bytes to publish (``outputs``:
    object_pose, fingertip_displacements, potential_energy, each None where nothing is
    published; all None if rejected), whether the case starts a new episode, whether tracking
    was restarted because the stamp went backwards, a reason for problems, the joint torques of
    the solved state (:func:`~softfinger_ros.core.joint_statics.joint_torques`; None if
    rejected), ``predicted_effort`` (only for a valid grasp) and ``grasp_state`` (every solved
    input).
    """

    case: InputCase
    stamp_ns: int
    state: GraspState | None = None
    outputs: tuple = (None, None, None)
    new_episode: bool = False
    restarted: bool = False
    reason: str = ''
    torques: tuple[float, float] | None = None
    effort: bytes | None = None
    grasp: bytes | None = None


@dataclass
class SolverPipeline:
    """
    solver_node without the middleware (see the module doc).

    Counters survive reconfiguration.
    """

    gripper: TwoFingerGripper
    mapping: JointMapping = field(default_factory=JointMapping)
    frame_id: str = contract.FRAME_ID

    def __post_init__(self) -> None:
        self.solver = QuasiStaticSolver(self.gripper)
        self.counters: dict[str, int] = {key: 0 for key in COUNTER_KEYS}
        self.last_case: InputCase | None = None
        self.last_stamp_ns: int | None = None
        self.last_reason = ''
        self.last_state: GraspState | None = None    # of the input at last_stamp_ns (markers)

    def reconfigure(self, gripper: TwoFingerGripper, mapping: JointMapping, frame_id: str) -> None:
        """Swap the model atomically; tracking restarts from first contact."""
        self.gripper, self.mapping, self.frame_id = gripper, mapping, frame_id
        self.solver = QuasiStaticSolver(gripper)
        self.last_stamp_ns = None
        self.last_case = None
        self.last_state = None

    @property
    def signature(self) -> str:
        return model_signature(self.gripper, self.mapping)

    def handle(self, msg) -> HandleResult:
        """
        Handle one input: every check (``JointMapping.angles``), the solve and its outputs.

        A guard makes sure nothing non-finite is published (then the case is
        ``NON_FINITE_OUTPUT`` and nothing is).
        """
        self.counters[INPUTS_RECEIVED] += 1
        stamp = msg.header.stamp
        stamp_ns = hot_path.stamp_ns(stamp)
        try:
            theta_r, theta_l = self.mapping.angles(msg)
        except InputError as error:
            if error.case.skipped:    # not for this node: no episode, no stamp, no status change
                self.counters[error.case.value] += 1
                return HandleResult(error.case, stamp_ns)
            return self._finish(HandleResult(error.case, stamp_ns, reason=str(error)))
        last_stamp_ns = self.last_stamp_ns
        restarted = last_stamp_ns is not None and stamp_ns < last_stamp_ns
        if restarted:
            self.counters[STAMP_BACKWARDS] += 1
            self.solver.reset()
        self.last_stamp_ns = stamp_ns
        state = self.last_state = self.solver.solve(theta_r, theta_l)
        status = state.status
        reason = ''
        if status is _OK:
            if not _finite_outputs(state):
                return self._finish(HandleResult(
                    InputCase.NON_FINITE_OUTPUT, stamp_ns, restarted=restarted,
                    reason=f'the solution at theta_r={theta_r:.6g}, theta_l={theta_l:.6g} rad is '
                           f'not finite (x={state.x!r}, y={state.y!r}, energy={state.energy!r}): '
                           'nothing published'))
            case = _CASE_OK
        elif status is _NO_CONTACT:
            case = _CASE_NO_CONTACT
        elif status is _OUT_OF_DOMAIN:
            case = InputCase.OUT_OF_DOMAIN
            reason = (f"fingertip outside the model's validity domain (d_r={state.d_r:.6g} m, "
                      f'd_l={state.d_l:.6g} m, radius {self.gripper.fingertip.radius:.6g} m)')
        else:                                   # GraspStatus.NO_MINIMUM, the last one
            case = InputCase.NO_MINIMUM
            reason = (f'no local minimum of the energy near the tracked one at '
                      f'theta_r={theta_r:.6g}, '
                      f'theta_l={theta_l:.6g} rad: the object is squeezed out')
        torques = joint_torques(self.gripper, state)
        sec, nanosec = stamp.sec, stamp.nanosec
        frame_id = self.frame_id
        if case is _CASE_OK:
            mapping = self.mapping
            effort_r, effort_l = mapping.efforts(*torques)
            effort = hot_path.predicted_effort(frame_id, (mapping.right_joint, mapping.left_joint),
                                               sec, nanosec, effort_r, effort_l)
            outputs = (hot_path.object_pose(frame_id, sec, nanosec, state.x, state.y,
                                            state.theta_obj),
                       hot_path.fingertip_displacements(frame_id, sec, nanosec, state.d_r,
                                                        state.d_l, state.force_r, state.force_l),
                       hot_path.potential_energy(state.energy))
        elif case is _CASE_NO_CONTACT:
            effort = None
            outputs = (None, hot_path.fingertip_displacements(frame_id, sec, nanosec, state.d_r,
                                                              state.d_l, state.force_r,
                                                              state.force_l),
                       hot_path.potential_energy(0.0))
        else:       # the model does not hold or has no minimum: only grasp_state says so
            effort, outputs = None, (None, None, None)
        grasp = grasp_state_bytes(state, torques, stamp_ns, frame_id)
        return self._finish(HandleResult(case, stamp_ns, state, outputs, False, restarted,
                                         reason, torques, effort, grasp))

    def handle_run(self, block: cdr.JointStateBlock) -> SolvedRun | None:
        """
        Handle the first inputs of ``block`` at once, exactly as :meth:`handle` would.

        The run: the longest prefix whose angles :meth:`JointMapping.block_angles` accepts, whose
        stamps do not go backwards and whose solutions are valid grasps (finite outputs) or no
        contact: the cases that need no reason. None if the first input is not such. The
        solver tracks from the run's last state (an input solved past it is solved again by
        :meth:`handle`); the counters and the last case, stamp and state change only with
        :meth:`SolvedRun.commit`.
        """
        theta_r, theta_l = self.mapping.block_angles(block.names, block.position)
        stamps_ns = block.sec[:len(theta_r)] * 1_000_000_000 + block.nanosec[:len(theta_r)]
        previous = np.empty_like(stamps_ns)
        previous[1:] = stamps_ns[:-1]
        if len(previous):
            previous[0] = stamps_ns[0] if self.last_stamp_ns is None else self.last_stamp_ns
        forward = stamps_ns >= previous
        count = _leading(forward)
        solver = self.solver
        tracked = solver.tracked_theta_obj
        columns = np.array(solver.solve_run(theta_r[:count].tolist(), theta_l[:count].tolist()),
                           dtype=float).reshape(-1, len(RUN_COLUMNS))
        ok = columns[:, 0] == 1.0
        finite = ~ok | np.isfinite(columns[:, _PUBLISHED_COLUMNS]).all(axis=1)
        solved, count = len(columns), _leading(finite)
        if count < solved or count < len(theta_r):      # solve the next one again in handle
            solver.track_from(tracked if count == 0 else
                              columns[count - 1, 1] if ok[count - 1] else None)
        if count == 0:
            return None
        return SolvedRun(self, block.sec[:count], block.nanosec[:count], stamps_ns[:count],
                         ok[:count], columns[:count], theta_r[:count], theta_l[:count])

    def encode_run(self, run: SolvedRun, contact: bool) -> tuple:
        """
        Return the outputs of every input of ``run`` as rows, as :meth:`handle` encodes them.

        (object_pose, fingertip_displacements, potential_energy, predicted_effort, grasp_state)
        by the :mod:`~softfinger_ros.logic.hot_path` encoders, for a valid grasp (``contact``)
        or without contact (object_pose and predicted_effort None): row i is input i's bytes
        had it that case.
        """
        frame_id, sec, nanosec = self.frame_id, run.sec, run.nanosec
        disp = hot_path.fingertip_displacements(frame_id, sec, nanosec, run.d_r, run.d_l,
                                                run.force_r, run.force_l)
        grasp_sec, grasp_nanosec = np.divmod(run.stamps_ns, 1_000_000_000)
        grasp = hot_path.grasp_state(
            frame_id, grasp_sec, grasp_nanosec, STATUS_CODES[_OK if contact else _NO_CONTACT],
            run.x, run.y, run.theta_obj, run.d_r, run.d_l, run.force_r, run.force_l, run.tau_r,
            run.tau_l, run.energy, run.theta_r, run.theta_l, run.rotational_stiffness)
        if not contact:
            return None, disp, hot_path.potential_energy(np.zeros(len(run))), None, grasp
        mapping = self.mapping
        pose = hot_path.object_pose(frame_id, sec, nanosec, run.x, run.y, run.theta_obj)
        effort = hot_path.predicted_effort(frame_id, (mapping.right_joint, mapping.left_joint),
                                           sec, nanosec, mapping.right_sign * run.tau_r,
                                           mapping.left_sign * run.tau_l)
        return pose, disp, hot_path.potential_energy(run.energy), effort, grasp

    def _finish(self, result: HandleResult) -> HandleResult:
        case = result.case
        self.counters[case._value_] += 1
        if case is not self.last_case:
            result.new_episode = True
            self.last_case = case
        if result.reason:
            result.reason = truncate(result.reason)
            self.last_reason = result.reason
        return result


# the published values (GraspState's fields x, y, theta_obj, d_r, d_l, energy, force_r and
# force_l, which equals force_r) must be finite: their columns of solve_run
_PUBLISHED_COLUMNS = [RUN_COLUMNS.index(name)
                      for name in ('x', 'y', 'theta_obj', 'd_r', 'd_l', 'energy', 'force')]


class SolvedRun:
    """
    Consecutive inputs solved by :meth:`SolverPipeline.handle_run`: valid grasps or no contact.

    Columns of the run, named as GraspState's fields (stamps, ``x, y, theta_obj, d_r, d_l,
    energy, force_r, force_l, rotational_stiffness``, the joint torques ``tau_r, tau_l``, 0
    without contact, ``theta_r, theta_l``) for :meth:`SolverPipeline.encode_run`, ``states``
    (GraspStates made on demand) and ``new_episode`` (an input whose case is not its
    predecessor's). The pipeline counts inputs only as :meth:`commit` reaches them, so a status
    in between reports the inputs up to it.
    """

    def __init__(self, pipeline: SolverPipeline, sec, nanosec, stamps_ns, ok, columns,
                 theta_r, theta_l):
        self.pipeline, self.sec, self.nanosec, self.stamps_ns = pipeline, sec, nanosec, stamps_ns
        self.ok, self.columns = ok, columns
        (_, self.theta_obj, self.d_r, self.d_l, self.energy, self.force_r, self.x, self.y,
         self.rotational_stiffness, _) = columns.T
        self.force_l = self.force_r
        self.states = _RunStates(self)
        self.theta_r, self.theta_l = theta_r, theta_l
        tau_r, tau_l = converged_joint_torques(pipeline.gripper, theta_r, theta_l,
                                               self.theta_obj, self.d_r, self.d_l)
        self.tau_r, self.tau_l = np.where(ok, tau_r, 0.0), np.where(ok, tau_l, 0.0)
        cases = np.where(ok, 1, 2)
        before = {_CASE_OK: 1, _CASE_NO_CONTACT: 2}.get(pipeline.last_case, 0)
        self.new_episode = cases != np.concatenate([[before], cases[:-1]])
        self.committed = 0
        self._ok_before = [0, *np.cumsum(ok).tolist()]     # valid grasps before each input

    def __len__(self) -> int:
        return len(self.ok)

    def commit(self, stop: int) -> None:
        """Count the inputs up to ``stop`` (exclusive) as :meth:`SolverPipeline.handle` does."""
        start = self.committed
        if stop <= start:
            return
        pipeline, counters = self.pipeline, self.pipeline.counters
        ok_before = self._ok_before
        ok = ok_before[stop] - ok_before[start]
        counters[INPUTS_RECEIVED] += stop - start
        counters[_CASE_OK._value_] += ok
        counters[_CASE_NO_CONTACT._value_] += stop - start - ok
        last_ok = ok_before[stop] > ok_before[stop - 1]
        pipeline.last_case = _CASE_OK if last_ok else _CASE_NO_CONTACT
        pipeline.last_stamp_ns = int(self.stamps_ns[stop - 1])
        pipeline.last_state = self.states[stop - 1]
        self.committed = stop


class _RunStates(Sequence):
    """The GraspState of each input of a :class:`SolvedRun`, as :meth:`SolverPipeline.handle`."""

    def __init__(self, run: SolvedRun):
        self.run = run

    def __len__(self) -> int:
        return len(self.run)

    def __getitem__(self, i: int) -> GraspState:
        run = self.run
        ok, theta_obj, d_r, d_l, energy, force, x, y, stiffness, iterations = (
            run.columns[i].tolist())
        return GraspState(float(run.theta_r[i]), float(run.theta_l[i]),
                          _OK if ok else _NO_CONTACT, theta_obj, d_r, d_l, energy, force, force,
                          x, y, stiffness, int(iterations))


def _leading(mask: np.ndarray) -> int:
    """Return how many of ``mask``'s first values are all True."""
    return len(mask) if mask.all() else int(np.argmin(mask))


def _finite_outputs(state: GraspState) -> bool:
    """Whether every value published of a solved ``state`` (x, y, theta_obj, d, U, F) is finite."""
    # A NaN or infinite term makes the sum non-finite, so a finite sum settles it in one call;
    # only a non-finite one (or an overflow of finite terms) needs the terms checked one by one.
    if math.isfinite(state.x + state.y + state.theta_obj + state.d_r + state.d_l + state.energy
                     + state.force_r + state.force_l):
        return True
    return all(math.isfinite(v) for v in (state.x, state.y, state.theta_obj, state.d_r,
                                          state.d_l, state.energy, state.force_r, state.force_l))
