# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Calibration of the model from recorded measurements: predictions along a joint path, the fit.

A recording is the finger joints' path (:class:`JointPath`, the driver's positions in the order
the node solves them) and measurements matched to its samples (:class:`Measurements`, one kind
each, :mod:`softfinger_ros.core.sensor_model`). :func:`predict_path` re-tracks the minimum of
eq. 27 along the whole path as solver_node does (Sec. V-A: warm-started from sample to sample,
restarting where the node restarts); :func:`fit_recordings` fits any of :data:`FITTABLE` to one
or several recordings (each name shared by all, or fitted per recording: an object's width) by
nonlinear least squares (``scipy.optimize.least_squares``, soft-L1 loss, every residual divided
by its recording's noise level of its kind), re-tracking every path for every trial parameter
set (:func:`fit_parameters`: one recording).

Before fitting, the Jacobian's rank says which requested parameters the measurements determine:
the tracked equilibrium does not depend on E (eq. 27 is E times a function of the geometry), the
model depends on the fingertip radius and the object's width only through 2a + W_obj
(eqs. 17-22), and efforts in unknown units determine only E times their scale. Such parameters
are held at their start values, with a one-line verdict; docs/calibration.md has the table. The
rank is judged again at the estimate (a parameter undetermined there is held and the rest fitted
again), and samples without a grasp at the start come back in once the estimate predicts them.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
import math
import time
from typing import Callable, NamedTuple

import numpy as np
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.frames import closing_angle
from softfinger_ros.core.gripper import (GraspState, GraspStatus, newton_terms,
                                         QuasiStaticSolver, TwoFingerGripper)
from softfinger_ros.core.joint_statics import minimum_joint_torques
from softfinger_ros.core.sensor_model import axial_forces, KINDS, object_centre, wrapped


EFFORT_UNITS = 'effort units per N m'


@dataclass(frozen=True)
class Fittable:
    """
    One parameter the fit can estimate (a field of :class:`CalibrationParameters`).

    ``unit`` of its value; ``hold_rank``: where the measurements determine only a combination
    of several, the one of lowest rank is held; ``offset``: a joint offset, fitted as value -
    start and shown in degrees too (the others as log(value / start)); ``effort_scale``: a joint
    effort's scale, which only efforts depend on.
    """

    name: str
    unit: str
    hold_rank: int
    offset: bool = False
    effort_scale: bool = False


FITTABLE = {p.name: p for p in (        # in the order they are listed
    Fittable('young_modulus', 'Pa', 0),
    Fittable('fingertip_radius', 'm', 1),
    Fittable('finger_length', 'm', 5),
    Fittable('finger_spacing', 'm', 4),
    Fittable('object_width', 'm', 6),
    Fittable('right_offset', 'rad', 7, offset=True),
    Fittable('left_offset', 'rad', 8, offset=True),
    Fittable('right_effort_scale', EFFORT_UNITS, 2, effort_scale=True),
    Fittable('left_effort_scale', EFFORT_UNITS, 3, effort_scale=True))}
EFFORT_SCALES = tuple(name for name, p in FITTABLE.items() if p.effort_scale)
DEFAULT_NOISE = {'orientation': math.radians(0.1), 'position': 2e-4, 'force': 0.1,
                 'effort': 0.01}
RANK_TOLERANCE = 1e-4     # singular value / largest below this: a direction the data do not see
CORRELATION_SHOWN = 0.9
LOSS_SCALE = 3.0          # soft-L1 loss: residuals beyond 3 noise levels weigh less and less
PENALTY = 10.0            # [noise levels] a measurement the trial model cannot predict
STEP = 1e-6               # forward-difference step of the fit coordinates
NO_GRASP_LIMIT = 0.5      # more unpredictable measurements than this fraction: no converged fit
MAX_ROUNDS = 4            # fits again while samples come back in or the noise levels change
CONFIGURATION_SPAN = 1e-3  # [rad] used samples within this of one another: one configuration
CONTACT_FRACTION = 0.05   # a measured force or effort above this part of its largest: contact
CONTACT_RUN = 5           # ... in this many consecutive samples
SPOILED_LEVEL = 3.0       # running median of |residual| / noise above this: not explained
SPOILED_SECONDS = 0.5     # [s] ... for this long (the running median's window too)
CHI2_LIMIT = 4.0          # a kind's reduced chi-square above this: the model does not explain it
_OK, _NO_CONTACT = GraspStatus.OK, GraspStatus.NO_CONTACT


class CalibrationError(ValueError):
    """Measurements or a fit that cannot give a calibrated model; the message says why."""


@dataclass(frozen=True)
class CalibrationParameters:
    """
    Everything the predicted measurements depend on, in SI units.

    The model (docs/model.md, "The paper's parameters"), the joint mapping's offsets and signs
    (``theta = sign * (position - offset)``) and each joint effort's scale (driver effort units
    per N m of joint torque: 1 for efforts in N m).
    """

    young_modulus: float
    fingertip_radius: float
    finger_length: float
    finger_spacing: float
    object_width: float
    right_offset: float = 0.0
    left_offset: float = 0.0
    right_effort_scale: float = 1.0
    left_effort_scale: float = 1.0
    right_sign: int = 1
    left_sign: int = 1

    def gripper(self) -> TwoFingerGripper:
        """Return the model's two-finger gripper, its object point at the object's centre."""
        return TwoFingerGripper(HemisphericalFingertip(self.fingertip_radius, self.young_modulus),
                                self.finger_length, self.finger_spacing, self.object_width)

    def value(self, name: str) -> float:
        return float(getattr(self, name))

    def with_values(self, values: dict[str, float]) -> CalibrationParameters:
        return replace(self, **values)


@dataclass(frozen=True)
class JointPath:
    """
    The finger joints' path as the node solves it: stamps [ns] and driver positions [rad].

    ``restart[i]`` is true where the node restarts tracking before sample i (its stamp went
    backwards).
    """

    stamps_ns: np.ndarray
    right_position: np.ndarray
    left_position: np.ndarray
    restart: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps_ns)


@dataclass(frozen=True)
class Measurements:
    """
    Measured values of one kind, each matched to a path sample.

    ``index`` [sample], ``channel`` (:data:`sensor_model.CHANNELS`), ``value`` (SI, efforts in
    the driver's units).
    """

    kind: str
    index: np.ndarray
    channel: np.ndarray
    value: np.ndarray

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'unknown measurement kind {self.kind!r}; known: {KINDS}')

    def __len__(self) -> int:
        return len(self.index)


@dataclass(frozen=True)
class PathPrediction:
    """
    The tracked grasp at every path sample and what each kind of sensor would read there.

    ``channels(kind)`` is an (N, channels) array: NaN where the node publishes no prediction
    (no valid grasp; for forces and efforts, open fingers predict 0).
    """

    params: CalibrationParameters
    status: np.ndarray            # GraspStatus values
    theta_r: np.ndarray
    theta_l: np.ndarray
    theta_obj: np.ndarray
    d_r: np.ndarray
    d_l: np.ndarray
    force: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.status == _OK.value

    def channels(self, kind: str) -> np.ndarray:
        p, valid = self.params, self.valid
        if kind in ('orientation', 'position'):
            if kind == 'orientation':
                columns = (self.theta_obj,)
            else:
                columns = object_centre(p.gripper(), self.theta_r, self.theta_l, self.theta_obj,
                                        self.d_l)
            return np.where(valid[:, None], np.column_stack(columns), np.nan)
        open_fingers = self.status == _NO_CONTACT.value
        force = np.where(valid, self.force, 0.0)
        if kind == 'force':
            columns = axial_forces(self.theta_r, self.theta_l, self.theta_obj, force, force)
        else:
            tau_r, tau_l = minimum_joint_torques(p.finger_length, self.theta_r, self.theta_l,
                                                 self.theta_obj, self.d_r, self.d_l, force)
            columns = (p.right_effort_scale * p.right_sign * tau_r,
                       p.left_effort_scale * p.left_sign * tau_l)
        values = np.column_stack(columns)
        values[open_fingers] = 0.0
        return np.where((valid | open_fingers)[:, None], values, np.nan)


def predict_path(params: CalibrationParameters, path: JointPath) -> PathPrediction:
    """Track the minimum along ``path`` as solver_node does and return the predictions."""
    theta_r = closing_angle(params.right_sign, path.right_position, params.right_offset)
    theta_l = closing_angle(params.left_sign, path.left_position, params.left_offset)
    solver = QuasiStaticSolver(params.gripper())
    solve, reset = solver.solve, solver.reset
    states = []
    append = states.append
    for r, left, restart in zip(theta_r.tolist(), theta_l.tolist(), path.restart.tolist()):
        if restart:
            reset()
        append(solve(r, left))
    if not states:
        raise CalibrationError('the joint path is empty')
    columns = dict(zip(GraspState._fields, zip(*states)))
    status = np.array([s.value for s in columns['status']])
    theta_obj, d_r, d_l, force = (np.array(columns[name], dtype=float)
                                  for name in ('theta_obj', 'd_r', 'd_l', 'force_r'))
    return PathPrediction(params, status, theta_r, theta_l, theta_obj, d_r, d_l, force)


def settle_path(params: CalibrationParameters, path: JointPath, branch: PathPrediction
                ) -> PathPrediction:
    """
    Return the minima of eq. 27 for ``params`` next to a tracked ``branch``, all samples at once.

    Newton's method on d log U*/d theta_obj (U* = (pi E / 3) D^3 / C^2, C = cos phi_r +
    cos phi_l; the solver's step, :func:`~softfinger_ros.core.gripper.newton_terms`, on arrays)
    from the branch's theta_obj at every valid sample: for parameters a small step from the
    branch's, this is the branch's continuation, as tracking would find it; the Jacobian of a fit
    uses it instead of re-tracking the path per column.
    Samples where the branch has no valid grasp keep its status; so does one whose Newton step
    leaves the model (a face turned away).
    """
    theta_r = closing_angle(params.right_sign, path.right_position, params.right_offset)
    theta_l = closing_angle(params.left_sign, path.left_position, params.left_offset)
    gripper = params.gripper()
    length, span = gripper.finger_length, gripper.contact_span
    joints = cos_jr, sin_jr, cos_jl, sin_jl = (np.cos(theta_r), np.sin(theta_r), np.cos(theta_l),
                                               np.sin(theta_l))
    dx = gripper.finger_spacing - length * (sin_jr + sin_jl)
    dy = length * (cos_jr - cos_jl)
    theta = np.where(branch.valid, branch.theta_obj, 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        for _ in range(3):
            *_, slope, curvature = newton_terms(dx, dy, span, np.cos(theta), np.sin(theta),
                                                *joints)
            theta = theta - slope / curvature
        total, cos_r, cos_l, c_sum, _, _ = newton_terms(dx, dy, span, np.cos(theta),
                                                        np.sin(theta), *joints)
        held = branch.valid & (total > 0.0) & (cos_r > 0.0) & (cos_l > 0.0) & np.isfinite(theta)
    status = np.where(held | ~branch.valid, branch.status, GraspStatus.NO_MINIMUM.value)
    force = math.pi * params.young_modulus * total ** 2 / c_sum ** 2
    return PathPrediction(params, status, theta_r, theta_l, theta, total * cos_r / c_sum,
                          total * cos_l / c_sum, force)


def residuals(measurements: Measurements, prediction: PathPrediction) -> np.ndarray:
    """Return measured minus predicted (orientations wrapped), NaN where nothing is predicted."""
    predicted = prediction.channels(measurements.kind)[measurements.index, measurements.channel]
    difference = measurements.value - predicted
    return wrapped(difference) if measurements.kind == 'orientation' else difference


def noise_level(residual: np.ndarray, channel: np.ndarray) -> float | None:
    """
    Estimate white measurement noise [unit of the kind] from consecutive residuals.

    The model's error along a smooth joint path changes little from one sample to the next, so
    the differences of consecutive residuals of a channel are the noise's (variance 2 sigma^2);
    their median absolute deviation makes the estimate robust to outliers. None with fewer than
    eight differences.
    """
    deviations = []
    for c in np.unique(channel):
        r = residual[(channel == c) & np.isfinite(residual)]
        if len(r) > 1:
            deviations.append(np.diff(r))
    if not deviations or sum(len(d) for d in deviations) < 8:
        return None
    pooled = np.concatenate(deviations)
    return float(1.4826 * np.median(np.abs(pooled - np.median(pooled))) / math.sqrt(2.0))


def kinds_text(kinds) -> str:
    """Return 'object poses alone', 'fingertip forces and joint efforts', ... for verdicts."""
    pose = {'orientation', 'position'} & set(kinds)
    names = (['object poses'] if pose else []) + (['fingertip forces'] if 'force' in kinds else [])
    names += ['joint efforts'] if 'effort' in kinds else []
    if len(names) == 1:
        return names[0] + ' alone'
    return ', '.join(names[:-1]) + ' and ' + names[-1]


def format_value(name: str, value: float) -> str:
    """Return a parameter's value with its unit, offsets also in degrees."""
    if FITTABLE[name].offset:
        return f'{value:.6g} rad ({math.degrees(value):.4g} deg)'
    return f'{value:.6g} {FITTABLE[name].unit}'


@dataclass
class FitResult:
    """
    What :func:`fit_parameters` found.

    ``fitted``: the names fitted; ``held``: requested names held at their start values, each
    with its verdict; ``standard_errors`` [the parameter's unit]; ``correlations``: pairs above
    :data:`CORRELATION_SHOWN`; ``combinations``: what the data determine of held parameters,
    as (description, value, standard error, unit); ``noise`` per kind; residuals per kind before
    (at ``start``) and after (at ``estimate``).
    """

    start: CalibrationParameters
    estimate: CalibrationParameters
    fitted: list[str]
    held: list[tuple[str, str]]
    standard_errors: dict[str, float]
    correlations: list[tuple[str, str, float]]
    combinations: list[tuple[str, float, float, str]]
    noise: dict[str, float]
    residuals_before: dict[str, np.ndarray]
    residuals_after: dict[str, np.ndarray]
    evaluations: int
    seconds: float
    condition_number: float
    message: str
    excluded: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    after_sets: list[np.ndarray] = field(default_factory=list)   # per measurement set, NaN: out
    chi_square: dict[str, float] = field(default_factory=dict)   # reduced, per kind


@dataclass(frozen=True)
class Recorded:
    """
    One recording of a joint fit (:func:`fit_recordings`).

    Its path, its measurements, its start, the samples not fitted (``left_out``, or None) and
    the label its verdicts and correlations are given under.
    """

    path: JointPath
    measurements: list[Measurements]
    start: CalibrationParameters
    left_out: np.ndarray | None = None
    label: str = ''


class Column(NamedTuple):
    """A fitted coordinate: a parameter, of one recording or (``recording`` None) of all."""

    parameter: str
    recording: int | None


def predict_serially(jobs: list[tuple[CalibrationParameters, JointPath]]
                     ) -> list[PathPrediction]:
    """Return :func:`predict_path` of every (parameters, path), one after the other."""
    return [predict_path(params, path) for params, path in jobs]


class _Objective:
    """
    The scaled residual vector of a joint fit and its forward-difference Jacobian.

    Coordinates (one per column): log(value / start), offsets value - start; the residuals of
    every recording in order; ``predict_many`` re-tracks all the recordings' paths.
    """

    def __init__(self, recorded: list[Recorded], columns: list[Column],
                 noise: list[dict[str, float]], usable: list[list[np.ndarray]],
                 progress: Callable | None, predict_many: Callable):
        self.recorded, self.columns, self.noise, self.usable = recorded, columns, noise, usable
        self.progress, self.predict_many = progress, predict_many
        self.evaluations = 0
        self.jacobians = 0
        self.iterates: list[np.ndarray] = []
        self.started = time.monotonic()
        self._cache = None

    def params(self, u: np.ndarray, i: int) -> CalibrationParameters:
        """Return recording ``i``'s parameters at ``u``: the shared columns and its own."""
        start = self.recorded[i].start
        values = {}
        for (name, owner), x in zip(self.columns, u.tolist()):
            if owner is None or owner == i:
                base = start.value(name)
                values[name] = base + x if FITTABLE[name].offset else base * math.exp(x)
        return start.with_values(values)

    def _scaled(self, i: int, prediction: PathPrediction) -> tuple[np.ndarray, np.ndarray]:
        """Return recording ``i``'s scaled residuals with penalties, and which were predicted."""
        parts, masks = [], []
        for m, usable in zip(self.recorded[i].measurements, self.usable[i]):
            r = residuals(m, prediction)[usable] / self.noise[i][m.kind]
            predicted = np.isfinite(r)
            parts.append(np.where(predicted, r, PENALTY))
            masks.append(predicted)
        return np.concatenate(parts), np.concatenate(masks)

    def _evaluate(self, u: np.ndarray):
        """Return ([(scaled, predicted)] per recording, the predictions): all paths re-tracked."""
        key = u.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1:]
        self.evaluations += 1
        predictions = self.predict_many([(self.params(u, i), r.path)
                                         for i, r in enumerate(self.recorded)])
        parts = [self._scaled(i, p) for i, p in enumerate(predictions)]
        self._cache = (key, parts, predictions)
        return parts, predictions

    def residuals(self, u: np.ndarray) -> np.ndarray:
        return np.concatenate([vector for vector, _ in self._evaluate(u)[0]])

    def _settled(self, u: np.ndarray, i: int, branch: PathPrediction):
        return self._scaled(i, settle_path(self.params(u, i), self.recorded[i].path, branch))

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """
        Forward differences along the tracked branches (:func:`settle_path`).

        A residual that loses or gains its prediction counts as flat; a recording's residuals
        do not depend on another recording's own columns.
        """
        parts, branches = self._evaluate(u)
        settled = [self._settled(u, i, b)[0] for i, b in enumerate(branches)]
        columns = []
        for j, (_, owner) in enumerate(self.columns):
            step = np.array(u, dtype=float)
            step[j] += STEP
            column = []
            for i, ((_, mask), branch) in enumerate(zip(parts, branches)):
                if owner is not None and owner != i:
                    column.append(np.zeros(len(mask)))
                    continue
                perturbed, perturbed_mask = self._settled(step, i, branch)
                column.append(np.where(mask & perturbed_mask, (perturbed - settled[i]) / STEP,
                                       0.0))
            columns.append(np.concatenate(column))
        self.jacobians += 1
        self.iterates.append(np.array(u))
        rows = sum(len(mask) for _, mask in parts)
        return np.column_stack(columns) if columns else np.zeros((rows, 0))

    def iterated(self, intermediate_result) -> None:
        """
        ``least_squares``' callback after each iteration: one ``progress`` call.

        Its iteration count, the path evaluations so far, the soft-L1 cost
        0.5 sum f^2 rho((r / f)^2) at the iterate and the seconds since the fit began.
        """
        self.progress(int(intermediate_result.nit), int(intermediate_result.nfev),
                      float(intermediate_result.cost), time.monotonic() - self.started)


def _structural_verdict(involved: list[str], held: str, kinds: set[str],
                        start: CalibrationParameters, where: str = '') -> str:
    """
    Return the one-line verdict on parameters the data determine only in combination.

    ``where``: '' (the start), ' at the estimate', or ': it holds one joint configuration'
    (then the verdict is on "this recording").
    """
    group = set(involved)
    at = f'{held} is held at {format_value(held, start.value(held))}'
    if where.startswith(':'):
        if len(group) == 1:
            return f'{held} is not identifiable from this recording{where}; {at}'
        others = _listed([n for n in involved if n != held])
        return (f'{_listed(involved)} are not separately identifiable from this recording'
                f'{where}; {at}, and {others} fitted with it held')
    if group == {'young_modulus'} and not kinds & {'force', 'effort'}:
        return ('young_modulus is not identifiable from object poses alone: the equilibrium '
                f'does not depend on E (eq. 27 is E times a function of the geometry); {at}')
    if len(group) == 1 and held in EFFORT_SCALES and 'effort' not in kinds:
        return (f'{held} is not identifiable without joint efforts: nothing else depends on '
                f'it; {at}')
    if group == {'fingertip_radius', 'object_width'}:
        return ('fingertip_radius and object_width are not separately identifiable: the model '
                f'depends on 2a + W_obj only (eqs. 17-22); {at}')
    if ('young_modulus' in group and group - {'young_modulus'} <= set(EFFORT_SCALES)
            and 'force' not in kinds):
        names = ['young_modulus'] + [n for n in EFFORT_SCALES if n in group]
        return (f'{_listed(names)} are not separately identifiable from efforts in unknown '
                f'units: only E x scale is; {at}')
    if len(group) == 1:
        return (f'{held} is not identifiable from {kinds_text(kinds)}{where}: no measurement '
                f'depends on it; {at}')
    others = _listed([n for n in involved if n != held])
    return (f'{_listed(involved)} are not separately identifiable from {kinds_text(kinds)}'
            f'{where}: only a combination of them is; {at}, and {others} fitted with it held')


def identifiable(jacobian: np.ndarray, columns: list[Column], kinds: set[str],
                 recorded: list[Recorded], where: str = ''
                 ) -> tuple[list[Column], list[tuple[Column, str, frozenset[str]]]]:
    """
    Return (columns to fit, [(column held, verdict, the combination)]) from the Jacobian's rank.

    Columns are normalised first; a zero column is a parameter nothing depends on, a singular
    value below :data:`RANK_TOLERANCE` of the largest a combination the data do not see, whose
    parameter of lowest :attr:`Fittable.hold_rank` is held (a shared one before a recording's own).
    ``where`` as :func:`_structural_verdict`; a recording's own parameter's verdict begins
    with its label when there are several.
    """
    free, held = list(range(len(columns))), []

    def verdict(involved: list[int], k: int) -> str:
        name, owner = columns[k]
        names = list(dict.fromkeys(columns[i].parameter for i in involved))
        text = _structural_verdict(names, name, kinds, recorded[owner or 0].start, where)
        return (f'{recorded[owner].label}: {text}' if owner is not None and len(recorded) > 1
                else text)

    norms = np.linalg.norm(jacobian, axis=0)
    for k, norm in enumerate(norms.tolist()):
        if not norm > 1e-12 * max(float(norms.max(initial=0.0)), 1e-300):
            free.remove(k)
            held.append((columns[k], verdict([k], k), frozenset([columns[k].parameter])))
    while len(free) > 1:
        selected = jacobian[:, free]
        scaled = selected / np.linalg.norm(selected, axis=0)
        _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
        if singular[-1] >= RANK_TOLERANCE * singular[0]:
            break
        null = np.abs(vt[-1])
        involved = [k for k, v in zip(free, null.tolist()) if v >= 0.2 * null.max()]
        names = {columns[k].parameter for k in involved}
        name = min(names, key=lambda n: FITTABLE[n].hold_rank)
        k = next(k for k in involved if columns[k].parameter == name)
        free.remove(k)
        held.append((columns[k], verdict(involved, k),
                     frozenset(columns[i].parameter for i in involved)))
    return [columns[k] for k in free], held


def _combinations(held: list[tuple[Column, str, frozenset[str]]],
                  estimate: CalibrationParameters, errors: dict[str, float]
                  ) -> list[tuple[str, float, float, str]]:
    """Return what the data determine of held parameters: 2a + W_obj, E x effort scale."""
    out = []
    for (name, _), _, group in held:
        if group == {'fingertip_radius', 'object_width'} and 'object_width' in errors:
            out.append(('2 fingertip_radius + object_width',
                        2.0 * estimate.fingertip_radius + estimate.object_width,
                        errors['object_width'], 'm'))
        elif name == 'young_modulus' and len(group) > 1 and group <= {name, *EFFORT_SCALES}:
            for scale in EFFORT_SCALES:
                if scale in errors and scale in group:
                    out.append((f'young_modulus x {scale}',
                                estimate.young_modulus * estimate.value(scale),
                                estimate.young_modulus * errors[scale],
                                'Pa effort units per N m'))
    return out


def _listed(names: list[str]) -> str:
    """Return 'a', 'a and b', 'a, b and c'."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _noise(measurements, residual_sets, given) -> dict[str, float]:
    noise = {}
    for kind in {m.kind for m in measurements}:
        if kind in given:
            noise[kind] = float(given[kind])
            continue
        pairs = [(r, m) for m, r in zip(measurements, residual_sets) if m.kind == kind]
        r = np.concatenate([r for r, _ in pairs])
        channel = np.concatenate([m.channel for _, m in pairs])
        estimate = noise_level(r, channel)
        if estimate is None:
            estimate = DEFAULT_NOISE[kind]
        scale = float(np.nanmedian(np.abs(np.concatenate([m.value for _, m in pairs]))))
        noise[kind] = max(estimate, 1e-9 * scale, 1e-15)
    return noise


def fit_parameters(path: JointPath, measurements: list[Measurements],
                   start: CalibrationParameters, names: list[str], *,
                   noise: dict[str, float] | None = None, progress: Callable | None = None,
                   max_evaluations: int = 100, left_out: np.ndarray | None = None
                   ) -> FitResult:
    """Fit ``names`` to one recording: :func:`fit_recordings` of it alone."""
    return fit_recordings([Recorded(path, measurements, start, left_out)], names, noise=noise,
                          progress=progress, max_evaluations=max_evaluations)[0]


def fit_recordings(recorded: list[Recorded], names: list[str], per_recording=(), *,
                   noise: dict[str, float] | None = None, progress: Callable | None = None,
                   max_evaluations: int = 100, predict_many: Callable = predict_serially
                   ) -> list[FitResult]:
    """
    Fit ``names`` (of :data:`FITTABLE`) to several recordings at once; one result each.

    The names in ``per_recording`` are fitted once per recording (an object's width), the
    others once for all (the fingertip, the fingers, the joint offsets); the identifiability is
    judged on the joint Jacobian. Noise levels not given in ``noise`` are estimated per
    recording from its residuals (:func:`noise_level`) at the start and again at each estimate,
    and samples the estimate predicts are taken back in, for at most :data:`MAX_ROUNDS` fits.
    ``predict_many`` re-tracks a list of (parameters, path) (:func:`predict_serially`, or in
    parallel: the recordings are independent). ``progress(iteration, evaluations, cost,
    seconds)`` is called after every iteration of ``least_squares`` (its callback).
    CalibrationError if no measurement can be predicted, or the fit does not converge.
    """
    unknown = [n for n in [*names, *per_recording] if n not in FITTABLE]
    if unknown:
        raise CalibrationError(f"not fittable: {', '.join(unknown)} (fittable: "
                               f"{', '.join(FITTABLE)})")
    stray = [n for n in per_recording if n not in names]
    if stray:
        raise CalibrationError(f"fitted per recording but not fitted: {', '.join(stray)}")
    several = len(recorded) > 1

    def named(i: int, text: str) -> str:
        return f'{recorded[i].label}: {text}' if several else text

    recorded = [replace(r, measurements=[m for m in r.measurements if len(m)]) for r in recorded]
    for i, r in enumerate(recorded):
        if not r.measurements:
            raise CalibrationError(named(i, 'no measurements matched to the joint path'))
    started = time.monotonic()
    befores = predict_many([(r.start, r.path) for r in recorded])
    notes: list[list[str]] = [[] for _ in recorded]
    own_width = 'object_width' in names and ('object_width' in per_recording or not several)
    for i, r in enumerate(recorded):
        if _grasps_anywhere(befores[i], r.measurements):
            continue
        guess = first_contact_start(r.path, r.measurements, r.start) if own_width else None
        if guess is None or not _grasps_anywhere(predict_path(guess[0], r.path),
                                                 r.measurements):
            raise CalibrationError(named(i, (
                'the start model has no grasp at any measured sample'
                + (', nor with object_width from the first contact' if guess else '')
                + ': nothing to fit (check the joint mapping and object_width, or fit '
                  'object_width' + (' per recording' if several else '')
                + ' with forces or efforts)')))
        recorded[i] = replace(r, start=guess[0])
        notes[i].append(guess[1])
        befores[i] = predict_path(guess[0], r.path)
    fitted_in, raw_before = [], []
    for r, before in zip(recorded, befores):
        fitted_in.append([np.ones(len(m), dtype=bool) if r.left_out is None
                          else ~r.left_out[m.index] for m in r.measurements])
        raw_before.append([np.where(k, residuals(m, before), np.nan)
                           for k, m in zip(fitted_in[-1], r.measurements)])
    usable = [[np.isfinite(x) for x in sets] for sets in raw_before]
    if not any(us.any() for sets in usable for us in sets):
        raise CalibrationError('no measurement is left to fit: every one is left out')
    given = dict(noise or {})
    noises = [_noise(r.measurements, sets, given) for r, sets in zip(recorded, raw_before)]
    kinds = {m.kind for r in recorded for m in r.measurements}
    names = list(dict.fromkeys(names))
    columns = [Column(n, None) for n in names if n not in per_recording]
    columns += [Column(n, i) for i in range(len(recorded)) for n in names
                if n in per_recording]
    single = _one_configuration(recorded, usable)
    where = ': it holds one joint configuration' if single else ''
    probe = _Objective(recorded, columns, noises, usable, None, predict_many)
    free, held = identifiable(probe.jacobian(np.zeros(len(columns))), columns, kinds, recorded,
                              where)
    u = np.zeros(len(free))
    message, evaluations = 'nothing to fit: every requested parameter is held', probe.evaluations
    rounds = 0
    from scipy import optimize     # here: what reads recordings without fitting never loads it
    while True:
        objective = _Objective(recorded, free, noises, usable, progress, predict_many)
        converged = True
        if free:
            result = optimize.least_squares(objective.residuals, u, jac=objective.jacobian,
                                            loss='soft_l1', f_scale=LOSS_SCALE, x_scale='jac',
                                            method='trf', max_nfev=max_evaluations,
                                            callback=None if progress is None
                                            else objective.iterated)
            converged = result.status > 0
            u, message = result.x, str(result.message)
            why = '' if converged else _not_converged(objective, result, free)
        evaluations += objective.evaluations
        if free:        # identifiability at the estimate (or the last iterate) as well
            kept, more = identifiable(objective.jacobian(u), free, kinds, recorded,
                                      where or ' at the estimate')
            if more:        # fit the rest again from the start, these held at their starts
                held += more
                free, u = kept, np.zeros(len(kept))
                continue
        if not converged:
            raise CalibrationError(why + ''.join(f'; {verdict}' for _, verdict, _ in held))
        estimates = [objective.params(u, i) for i in range(len(recorded))]
        afters = predict_many([(e, r.path) for e, r in zip(estimates, recorded)])
        raw_after = [[np.where(k, residuals(m, after), np.nan)
                      for k, m in zip(ins, r.measurements)]
                     for ins, r, after in zip(fitted_in, recorded, afters)]
        # samples without a grasp at the start come back in once the estimate predicts them
        readmitted = [[us | np.isfinite(x) for us, x in zip(u_sets, r_sets)]
                      for u_sets, r_sets in zip(usable, raw_after)]
        grown = any(int(new.sum()) > int(old.sum()) for new_sets, old_sets
                    in zip(readmitted, usable) for new, old in zip(new_sets, old_sets))
        renewed = [_noise(r.measurements, [np.where(us, x, np.nan)
                                           for x, us in zip(r_sets, u_sets)], given)
                   for r, r_sets, u_sets in zip(recorded, raw_after, readmitted)]
        settled = all(0.75 < new[k] / old[k] < 1.33 for new, old in zip(renewed, noises)
                      for k in old)
        rounds += 1
        if (not grown and settled) or rounds >= MAX_ROUNDS:
            break
        usable, noises = readmitted, renewed
    for i, (r_sets, u_sets) in enumerate(zip(raw_after, usable)):
        lost = sum(int((~np.isfinite(x[us])).sum()) for x, us in zip(r_sets, u_sets))
        used = sum(int(us.sum()) for us in u_sets)
        if lost > NO_GRASP_LIMIT * used:
            raise CalibrationError(named(i, (
                f'the fit did not converge to a grasp: at the estimate {lost} of {used} '
                'measurements have no valid grasp to compare with')))
    errors, correlations, condition = _uncertainty(objective, u, free, estimates)
    seconds = time.monotonic() - started
    results = []
    for i, r in enumerate(recorded):
        mine = [column for column in free if column.recording in (None, i)]
        own_held = [h for h in held if h[0].recording in (None, i)]     # (column, verdict, group)
        own_errors = {name: errors[(name, owner)] for name, owner in mine}
        excluded: dict[str, int] = {}
        for m, us, k in zip(r.measurements, usable[i], fitted_in[i]):
            excluded[m.kind] = excluded.get(m.kind, 0) + int((~us & k).sum())
        results.append(FitResult(
            start=r.start, estimate=estimates[i], fitted=[name for name, _ in mine],
            held=[(name, verdict) for (name, _), verdict, _ in own_held],
            standard_errors=own_errors, correlations=correlations,
            combinations=_combinations(own_held, estimates[i], own_errors), noise=noises[i],
            residuals_before=_by_kind(r.measurements, raw_before[i]),
            residuals_after=_by_kind(r.measurements, raw_after[i]), evaluations=evaluations,
            seconds=seconds, condition_number=condition, message=message, excluded=excluded,
            notes=notes[i], after_sets=raw_after[i]))
    return results


def first_contact_start(path: JointPath, measurements: list[Measurements],
                        start: CalibrationParameters
                        ) -> tuple[CalibrationParameters, str] | None:
    """
    Return a start whose 2a + W_obj is the recording's span at first contact, and a note.

    First contact: the first of :data:`CONTACT_RUN` consecutive samples whose measured force or
    effort exceeds :data:`CONTACT_FRACTION` of its channel's largest (99th percentile). There
    the fingertips just touch the upright object, D = 0 in eqs. 17-20:
    2a + W_obj = W_fi - L (sin theta_r + sin theta_l). None without forces or efforts.
    """
    first = None
    for m in measurements:
        if m.kind not in ('force', 'effort'):
            continue
        for c in np.unique(m.channel):
            order = np.argsort(m.index[m.channel == c], kind='stable')
            values = np.abs(m.value[m.channel == c][order])
            index = m.index[m.channel == c][order]
            if len(values) < CONTACT_RUN or not np.isfinite(values).all():
                continue
            above = values > CONTACT_FRACTION * np.percentile(values, 99)
            held = np.convolve(above, np.ones(CONTACT_RUN, dtype=int), 'valid') == CONTACT_RUN
            if held.any():          # the first of a run of samples in contact (not an outlier)
                hit = int(index[int(np.argmax(held))])
                first = hit if first is None else min(first, hit)
    if first is None:
        return None
    theta_r = closing_angle(start.right_sign, path.right_position[first], start.right_offset)
    theta_l = closing_angle(start.left_sign, path.left_position[first], start.left_offset)
    span = start.finger_spacing - start.finger_length * (math.sin(theta_r) + math.sin(theta_l))
    width = span - 2.0 * start.fingertip_radius
    if not width > 0.0:
        return None
    seconds = (int(path.stamps_ns[first]) - int(path.stamps_ns[0])) / 1e9
    note = (f'the start has no grasp at any measured sample: object_width starts at {width:.6g} m '
            f'instead, from the first contact at {seconds:.2f} s (closing angles '
            f'{math.degrees(theta_r):+.2f} and {math.degrees(theta_l):+.2f} deg, where '
            f'2a + W_obj = W_fi - L (sin theta_r + sin theta_l))')
    return start.with_values({'object_width': width}), note


def spoiled_intervals(path: JointPath, measurements: list[Measurements],
                      residual_sets: list[np.ndarray], noise: dict[str, float]
                      ) -> list[tuple[str, int, int, float]]:
    """
    Return (kind, first stamp, last stamp [ns], median |residual| / noise) of spoiled intervals.

    An interval is spoiled where a kind's running median of |residual| / noise level, over
    :data:`SPOILED_SECONDS`, stays above :data:`SPOILED_LEVEL` for that long (slip, a release, a
    tracker that lost its marker, a bump): the median ignores isolated outliers, the noise level
    (from consecutive residuals) does not grow with a lasting offset.
    """
    from scipy import ndimage      # here: what reads recordings without fitting never loads it
    found = []
    for kind in KINDS:
        parts = [(path.stamps_ns[m.index], r) for m, r in zip(measurements, residual_sets)
                 if m.kind == kind]
        if not parts:
            continue
        stamps = np.concatenate([t for t, _ in parts])
        z = np.abs(np.concatenate([r for _, r in parts])) / noise[kind]
        finite = np.isfinite(z)
        stamps, z = stamps[finite], z[finite]
        order = np.argsort(stamps, kind='stable')
        stamps, z = stamps[order], z[order]
        if len(z) < 3:
            continue
        step = float(stamps[-1] - stamps[0]) / (len(z) - 1)    # channels share stamps
        width = max(3, int(round(SPOILED_SECONDS * 1e9 / max(step, 1.0))) | 1)
        running = ndimage.median_filter(z, size=min(width, len(z) - (len(z) % 2 == 0)),
                                        mode='nearest')
        flagged = running > SPOILED_LEVEL
        edges = np.flatnonzero(np.diff(np.concatenate(([0], flagged.astype(int), [0]))))
        for first, end in zip(edges[::2].tolist(), edges[1::2].tolist()):
            t0, t1 = int(stamps[first]), int(stamps[end - 1])
            if t1 - t0 >= SPOILED_SECONDS * 1e9:
                found.append((kind, t0, t1, float(np.median(z[first:end]))))
    return found


def reduced_chi_square(residual: np.ndarray, noise: float) -> float:
    """
    Return the reduced chi-square of residuals within five robust spreads of their median.

    sum((r / noise)^2) / n: about 1 where the model explains the recording down to its noise.
    """
    r = residual[np.isfinite(residual)]
    if not len(r):
        return math.nan
    spread = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    inliers = r[np.abs(r - np.median(r)) <= 5.0 * max(spread, 1e-300)]
    return float(np.mean((inliers / noise) ** 2)) if len(inliers) else math.nan


def _grasps_anywhere(prediction: PathPrediction, measurements: list[Measurements]) -> bool:
    """Return whether the prediction has a valid grasp at any measured sample."""
    return any(bool(prediction.valid[m.index].any()) for m in measurements)


def _one_configuration(recorded: list[Recorded], usable: list[list[np.ndarray]]) -> bool:
    """Return whether every usable measurement is at one joint configuration (within a span)."""
    right, left = [], []
    for r, sets in zip(recorded, usable):
        index = np.concatenate([m.index[us] for m, us in zip(r.measurements, sets)])
        right.append(r.path.right_position[index])
        left.append(r.path.left_position[index])
    right, left = np.concatenate(right), np.concatenate(left)
    if not len(right):
        return False
    return bool(np.ptp(right) < CONFIGURATION_SPAN and np.ptp(left) < CONFIGURATION_SPAN)


def _by_kind(measurements, residual_sets) -> dict[str, np.ndarray]:
    out: dict[str, list] = {}
    for m, r in zip(measurements, residual_sets):
        out.setdefault(m.kind, []).append(r)
    return {kind: np.concatenate(parts) for kind, parts in out.items()}


def column_label(column: Column, recorded: list[Recorded]) -> str:
    """Return 'object_width' for a shared column, 'object_width[LABEL]' for a recording's own."""
    name, owner = column
    return name if owner is None or len(recorded) == 1 else f'{name}[{recorded[owner].label}]'


def _not_converged(objective: _Objective, result, free: list[Column]) -> str:
    """Return why least_squares stopped without converging, and what was still moving."""
    moving = []
    if len(objective.iterates) >= 2:
        change = np.abs(objective.iterates[-1] - objective.iterates[-2])
        moving = [column_label(n, objective.recorded) for n, c in zip(free, change.tolist())
                  if c > 1e-4]
    what = f": {', '.join(moving)} still moving" if moving else ''
    if result.status == 0:
        return (f'the fit did not converge within {objective.evaluations} evaluations of the '
                f'path{what} (start values far off? give a --params-file closer to the gripper)')
    return f'the fit did not converge: {result.message}{what}'


def _uncertainty(objective: _Objective, u: np.ndarray, free: list[Column],
                 estimates: list[CalibrationParameters]
                 ) -> tuple[dict[Column, float], list[tuple[str, str, float]], float]:
    """
    Return standard errors, correlations above the limit and the Jacobian's condition number.

    The covariance of the robust fit, s^2 (J^T W J)^-1, with W the soft-L1 loss's weights and
    s^2 their weighted residual variance; standard errors in the parameters' own units.
    """
    if not free:
        return {}, [], 1.0
    jacobian = objective.jacobian(u)
    scaled = objective.residuals(u)
    weights = 1.0 / np.sqrt(1.0 + (scaled / LOSS_SCALE) ** 2)
    dof = max(len(scaled) - len(free), 1)
    variance = float(np.sum(weights * scaled ** 2) / dof)
    information = jacobian.T @ (weights[:, None] * jacobian)
    covariance = variance * np.linalg.pinv(information)
    sd = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    errors = {(n, owner): float(s if FITTABLE[n].offset else s * estimates[owner or 0].value(n))
              for (n, owner), s in zip(free, sd.tolist())}
    labels = [column_label(c, objective.recorded) for c in free]
    correlations = []
    for i in range(len(free)):
        for j in range(i + 1, len(free)):
            rho = covariance[i, j] / (sd[i] * sd[j]) if sd[i] * sd[j] > 0 else 0.0
            if abs(rho) > CORRELATION_SHOWN:
                correlations.append((labels[i], labels[j], float(rho)))
    singular = np.linalg.svd(jacobian / np.linalg.norm(jacobian, axis=0), compute_uv=False)
    return errors, correlations, float(singular[0] / singular[-1])


def parameters_from(values: dict) -> CalibrationParameters:
    """Return the calibration parameters of a node's parameter values (names as the nodes')."""
    return CalibrationParameters(**{f.name: (int if f.name.endswith('_sign') else float)(
        values[f.name]) for f in fields(CalibrationParameters) if f.name in values})
