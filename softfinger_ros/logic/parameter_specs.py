# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ROS parameters of every node: one table of names, defaults (the paper's values), units and ranges.

``declare(node, specs)`` declares them with descriptors; every spec states its unit and what a
change of it rebuilds (:class:`Rebuild`). Each node's config dataclass
(:mod:`~softfinger_ros.logic.node_configs`) is built from, and checked against, its table;
:meth:`ModelConfig.from_values` builds the core objects of the model parameters and raises
ValueError with a reason for anything the core or the mapping rejects. Values come
as rclpy hands them over (a double array set through the parameter service is an
``array.array``); :func:`plain` turns them into lists first.

solver_node is the one place the model and the joint mapping are set (:data:`FOLLOWED_NAMES`):
it publishes their values as softfinger_msgs/GripperModel on ``gripper_model``
(:func:`gripper_model_message`), and stability_node and manipulation_node apply them
(:func:`followed_from_model`).
"""
from __future__ import annotations

import array
from dataclasses import dataclass, replace
import enum
import math
from typing import Any, Mapping, NamedTuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from softfinger_msgs.msg import GripperModel
from softfinger_ros import contract
from softfinger_ros.core.fingertip import HemisphericalFingertip
from softfinger_ros.core.grasp_markers import MarkerStyle
from softfinger_ros.core.gripper import TwoFingerGripper
from softfinger_ros.core.paper_parameters import (DEFAULT_FINGER_SPACING, DEFAULT_OBJECT_WIDTH,
                                                  PAPER_FINGER_LENGTH, PAPER_FINGERTIP_RADIUS,
                                                  PAPER_YOUNG_MODULUS)
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic.solver_pipeline import JointMapping


MAX_OFFSET = 5.0   # [m] |object_offset| per element: the largest length of the model (W_fi, L)

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL,
          list: ParameterType.PARAMETER_DOUBLE_ARRAY, type(None): ParameterType.PARAMETER_NOT_SET}
# a default of None: a list of strings or nothing (rclpy cannot declare an empty string array:
# dynamic typing, checked by check_value)


class Rebuild(enum.Flag):
    """What a change of a parameter rebuilds in its node (:attr:`ParamSpec.rebuilds`)."""

    NOTHING = 0
    CONFIG = enum.auto()        # the node's config (thresholds, frames, monitors): every spec's
    MODEL = enum.auto()         # the gripper model or the joint mapping: tracking restarts
    TIMER = enum.auto()         # the period of the node's periodic output (status, joint states)
    WATCHDOG = enum.auto()      # the period of manipulation_node's watchdog
    MARKERS = enum.auto()       # the grasp_markers timer (on, off, its period)


@dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter: name, default, description, unit ('' for none), range and what it rebuilds.

    The descriptor's description is ``text [unit]`` and then ``after`` (the units sit in
    brackets, as ``ros2 param describe`` has always shown them).
    """

    name: str
    default: Any
    text: str                   # the description without the unit
    unit: str = ''              # SI unit, '1' dimensionless, '' none (names, flags, frames)
    range: tuple | None = None  # (from, to[, step]) for numbers  # noqa: A003 (public API name)
    read_only: bool = False
    constraints: str = ''       # the descriptor's additional_constraints
    after: str = ''             # the description's text after the unit
    rebuilds: Rebuild = Rebuild.CONFIG    # what a change of it rebuilds (CONFIG always)

    def __post_init__(self):
        object.__setattr__(self, 'rebuilds', self.rebuilds | Rebuild.CONFIG)

    @property
    def description(self) -> str:
        """Return the descriptor's description: the text, ``[unit]``, the text after it."""
        return f'{self.text} [{self.unit}]{self.after}' if self.unit else self.text + self.after

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, type=_TYPES[type(self.default)],
                                description=self.description, read_only=self.read_only,
                                additional_constraints=self.constraints,
                                dynamic_typing=self.default is None)
        if self.range is not None:
            lo, hi, *step = self.range
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(
                    from_value=lo, to_value=hi, step=step[0] if step else 1)]
            else:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(lo), to_value=float(hi), step=0.0)]
        return d


def _rebuilding(rebuilds: Rebuild, *specs: ParamSpec) -> tuple[ParamSpec, ...]:
    return tuple(replace(spec, rebuilds=rebuilds) for spec in specs)


MODEL_PARAMETERS = _rebuilding(
    Rebuild.MODEL,
    ParamSpec('young_modulus', PAPER_YOUNG_MODULUS,
              "Young's modulus E of the fingertip material", 'Pa', (1.0e2, 1.0e11)),
    ParamSpec('fingertip_radius', PAPER_FINGERTIP_RADIUS,
              'radius a of the hemispherical fingertip', 'm', (1.0e-4, 1.0)),
    ParamSpec('finger_length', PAPER_FINGER_LENGTH,
              'finger length L, joint axis to fingertip centre', 'm', (1.0e-3, 5.0)),
    ParamSpec('finger_spacing', DEFAULT_FINGER_SPACING,
              'finger spacing W_fi, left joint axis to right joint axis', 'm', (1.0e-3, 5.0)),
    ParamSpec('object_width', DEFAULT_OBJECT_WIDTH,
              'object width W_obj between the two grasped faces', 'm', (1.0e-4, 5.0)),
    ParamSpec('object_offset', [0.0, 0.0],
              "point reported as object_pose, offset from the object's centre", 'm',
              after=": [along the left face's inward normal, along the face]; "
                    "[-object_width/2, 0] is the paper's reference point on the left face; "
                    'each element within +-5 m'),
)

MAPPING_PARAMETERS = _rebuilding(
    Rebuild.MODEL,
    ParamSpec('right_joint', contract.RIGHT_JOINT, 'JointState name of the right finger joint'),
    ParamSpec('left_joint', contract.LEFT_JOINT, 'JointState name of the left finger joint'),
    ParamSpec('right_sign', 1, "+1 if the driver's positive right position closes the finger, "
              '-1 if it opens it', '1', (-1, 1, 2)),
    ParamSpec('left_sign', 1, "+1 if the driver's positive left position closes the finger, -1 "
              'if it opens it', '1', (-1, 1, 2)),
    ParamSpec('right_offset', 0.0, 'driver position of the right joint with the finger parallel '
              '(model angle = sign * (position - offset))', 'rad', (-2 * math.pi, 2 * math.pi)),
    ParamSpec('left_offset', 0.0, 'driver position of the left joint with the finger parallel '
              '(model angle = sign * (position - offset))', 'rad', (-2 * math.pi, 2 * math.pi)),
    ParamSpec('min_angle', -0.5 * math.pi, 'smallest closing angle of either finger (after the '
              'mapping) that is solved; a JointState outside [min_angle, max_angle] is refused '
              "as 'angle out of range'", 'rad', (-math.pi, math.pi)),
    ParamSpec('max_angle', 0.5 * math.pi, 'largest closing angle of either finger (after the '
              'mapping) that is solved', 'rad', (-math.pi, math.pi)),
)

FOLLOWED_NAMES = tuple(spec.name for spec in MODEL_PARAMETERS + MAPPING_PARAMETERS)
"""Set on solver_node only; stability_node and manipulation_node follow its values."""
FOLLOWED_PARAMETERS = tuple(
    replace(spec, constraints='follows solver_node (its gripper_model in this namespace): set '
                              'it there; this value applies until solver_node is heard')
    for spec in MODEL_PARAMETERS + MAPPING_PARAMETERS)
"""The followers' declarations of the model and mapping parameters."""

HARDWARE_ID_PARAMETER = ParamSpec('hardware_id', 'softfinger_gripper',
                                  'hardware_id of the diagnostic statuses (REP-107)')

SOLVER_PARAMETERS = MODEL_PARAMETERS + MAPPING_PARAMETERS + (
    HARDWARE_ID_PARAMETER,
    ParamSpec('frame_id', contract.FRAME_ID, 'frame_id of all outputs: the gripper base frame'),
    ParamSpec('status_period', 1.0, 'period of the solver_status heartbeat; it is also '
              'published at once when the input case changes', 's', (0.01, 60.0),
              rebuilds=Rebuild.TIMER),
    ParamSpec('input_queue_depth', 1000, 'depth of the joint_states subscription queue',
              'messages',
              (1, 10000), read_only=True),
    ParamSpec('marker_rate', 30.0, 'grasp_markers (visualization_msgs/MarkerArray) are '
              'published at most this often, from the latest solved state; 0 = off',
              'Hz', (0.0, 1000.0), rebuilds=Rebuild.MARKERS),
    ParamSpec('object_height', MarkerStyle.object_height, "display only: the object's extent "
              'along its grasped faces in grasp_markers (its width is object_width)', 'm',
              (1.0e-4, 5.0)),
    ParamSpec('object_depth', MarkerStyle.object_depth, "display only: the object's extent out "
              "of the fingers' plane in grasp_markers", 'm', (1.0e-4, 5.0)),
    ParamSpec('publish_tf', True, 'publish the object on /tf (tf2_msgs/TFMessage) as the '
              'transform frame_id -> object_frame_id, for every valid grasp'),
    ParamSpec('object_frame_id', contract.OBJECT_FRAME_ID, 'child frame of the object on /tf: '
              "origin at the object_pose point, x along the left face's inward normal"),
)

_RIGID = '; .inf (the default) = rigid, e.g. a position-controlled joint'
STABILITY_INDEX_PARAMETERS = (   # the four stability-index statuses (logic/stability_statuses.py)
    ParamSpec('object_mass', 0.05, 'mass of the grasped object, whose weight the contacts hold',
              'kg', (0.0, 1.0e3)),
    ParamSpec('gravity', [0.0, 0.0, -9.81], 'gravity in gripper_base, 3 elements', 'm/s^2',
              after="; the default has the fingers' plane horizontal"),
    ParamSpec('external_force', [0.0, 0.0, 0.0], "external force on the object's centre that "
              'the grasp must resist as well, in gripper_base, 3 elements', 'N'),
    ParamSpec('external_torque', [0.0, 0.0, 0.0], 'external torque on the object about its '
              'centre, in gripper_base, 3 elements', 'N m'),
    ParamSpec('tau_slip', 4.0e4, 'interface shear strength of the shearing friction model '
              '(Cutkosky eq. 2)', 'Pa', (1.0, 1.0e9)),
    ParamSpec('roughness_shear_product', 3.04e5, 'Q (1 - nu^2) tau_shearing of Watanabe eq. 24: '
              'mu_soft = this / E', 'Pa', (1.0e-3, 1.0e12)),
    ParamSpec('torsion_shape_constant', 0.6, 'alpha_i of Watanabe eq. 25: torsion limit alpha_i '
              'a_c mu f_n', '1', (1.0e-3, 10.0)),
    ParamSpec('tangential_segments', 8, 'L of the friction polyhedron (Watanabe eq. 29)',
              'segments', (3, 16)),
    ParamSpec('moment_segments', 9, 'K of the friction polyhedron (Watanabe eq. 29); L (K - 1) '
              '+ 3 vertices per contact', 'segments', (2, 16)),
    ParamSpec('finger_stiffness_a', math.inf, 'finger stiffness k_a along the grasp force '
              'behind each fingertip (Cutkosky Sec. 5)', 'N/m', (0.0, math.inf), after=_RIGID),
    ParamSpec('finger_stiffness_b', math.inf, "finger stiffness k_b along the object's faces",
              'N/m', (0.0, math.inf), after=_RIGID),
    ParamSpec('finger_stiffness_alpha', math.inf, 'finger rotational stiffness k_alpha',
              'N m/rad', (0.0, math.inf), after=_RIGID),
    ParamSpec('tangential_stiffness_ratio', 1.0 / 3.0, 'tangential model of the grasp '
              'stiffness: k_t = this * d^2U/dd^2 per fingertip, the only source of K_yy '
              '(Cutkosky & Wright Sec. 5.3 pad shear, G = E / 3)', '1', (0.0, 100.0)),
    ParamSpec('warn_slip_margin', 2.0, 'slip/roll WARN when the slip margin is below this '
              '(ERROR below 1)', '1', (1.0, 1.0e3)),
    ParamSpec('warn_roll_margin', 1.5, 'slip/roll WARN when the roll margin is below this '
              '(ERROR below 1)', '1', (1.0, 1.0e3)),
    ParamSpec('warn_manipulability', 0.25, 'manipulability WARN when I_m (Watanabe eq. 21) is '
              'below this', '1', (0.0, 1.0e3)),
    ParamSpec('warn_wrench_load_ratio', 1.0, 'generable wrench WARN when I_f (Watanabe eq. 35) '
              '< this * (object weight + |external_force|); 0 disables', '1', (0.0, 1.0e3)),
    ParamSpec('wrench_period', 0.5, 'the generable wrench (a 6-D convex hull, 5-200 ms) is '
              'evaluated at most once per this; 0 = every publish', 's', (0.0, 3600.0)),
)

MEASUREMENT_PARAMETERS = (     # what a real gripper measures (logic/measurements.py)
    ParamSpec('pose_topic', '', "geometry_msgs/PoseStamped of the grasped object's tracked "
              "marker (camera, motion capture); '' = none", read_only=True),
    ParamSpec('pose_frame_id', contract.FRAME_ID, 'frame_id the object poses must have '
              '(others are counted as rejected): the gripper base frame'),
    ParamSpec('marker_offset', [0.0, 0.0, 0.0], "the object's centre seen from the tracked "
              "marker, in the marker's frame, and the object's turn from the marker's: [x, y, "
              'yaw]', 'm, m, rad'),
    ParamSpec('right_wrench_topic', '', 'geometry_msgs/WrenchStamped of a force sensor behind '
              "the right fingertip; '' = none", read_only=True),
    ParamSpec('left_wrench_topic', '', 'geometry_msgs/WrenchStamped of a force sensor behind '
              "the left fingertip; '' = none", read_only=True),
    ParamSpec('right_wrench_frame', '', "frame_id the right wrenches must have; '' = any"),
    ParamSpec('left_wrench_frame', '', "frame_id the left wrenches must have; '' = any"),
    ParamSpec('right_wrench_axis', '+z', "axis of the right sensor's frame along the "
              "fingertip's axis, towards the object: the force along it is the measured normal "
              'force (+x, -x, +y, -y, +z or -z)'),
    ParamSpec('left_wrench_axis', '+z', "axis of the left sensor's frame along the fingertip's "
              'axis, towards the object (+x, -x, +y, -y, +z or -z)'),
    ParamSpec('use_effort', False, "compare the joint_states' effort of the finger joints with "
              'the predicted joint torques'),
    ParamSpec('right_effort_scale', 1.0, "the driver's right effort per N m of joint torque (1 "
              'for efforts in N m)', '1/(N m)', (-1.0e9, 1.0e9)),
    ParamSpec('left_effort_scale', 1.0, "the driver's left effort per N m of joint torque",
              '1/(N m)', (-1.0e9, 1.0e9)),
    ParamSpec('stamp_tolerance', 0.005, 'a measurement belongs to the JointState nearest its '
              'stamp within this; farther ones are counted as unmatched', 's', (0.0, 10.0)),
)

RESIDUAL_PARAMETERS = (        # the model residual status (logic/residual_status.py)
    ParamSpec('residual_window', 1.0, 'the model residual status reports the errors of the '
              'measurements of this last period', 's', (0.01, 3600.0)),
    ParamSpec('residual_warn_orientation', math.radians(1.0), 'model residual WARN when the RMS '
              'orientation error exceeds this', 'rad', (0.0, math.pi)),
    ParamSpec('residual_error_orientation', math.radians(3.0), 'model residual ERROR above this '
              'RMS orientation error', 'rad', (0.0, math.pi)),
    ParamSpec('residual_warn_position', 1.0e-3, 'model residual WARN when the RMS distance of '
              "the object's centre exceeds this", 'm', (0.0, 5.0)),
    ParamSpec('residual_error_position', 3.0e-3, 'model residual ERROR above this RMS position '
              'error', 'm', (0.0, 5.0)),
    ParamSpec('residual_warn_force', 1.0, 'model residual WARN when the RMS error of the '
              'fingertip forces exceeds this', 'N', (0.0, 1.0e6)),
    ParamSpec('residual_error_force', 3.0, 'model residual ERROR above this RMS force error', 'N',
              (0.0, 1.0e6)),
    ParamSpec('residual_warn_torque', 0.05, 'model residual WARN when the RMS error of the '
              'joint torques (efforts / effort scale) exceeds this', 'N m', (0.0, 1.0e6)),
    ParamSpec('residual_error_torque', 0.15, 'model residual ERROR above this RMS torque error',
              'N m', (0.0, 1.0e6)),
)

STABILITY_PARAMETERS = FOLLOWED_PARAMETERS + (
    HARDWARE_ID_PARAMETER,
    ParamSpec('diagnostics_rate', 1.0,
              'rate of the DiagnosticArray on /diagnostics', 'Hz', (0.01, 100.0),
              rebuilds=Rebuild.TIMER),
    ParamSpec('stale_timeout', 3.0, 'statuses are STALE after this long without solver output',
              's', (0.01, 3600.0)),
    ParamSpec('warn_depth_margin_ratio', 0.25, "energy well WARN when a fingertip's depth "
              'margin a - d is below this fraction of the radius a', '1', (0.0, 1.0)),
    ParamSpec('warn_tilt_margin', 0.1, "energy well WARN when a face's tilt margin to the "
              "model's limit is below this", 'rad', (0.0, math.pi / 2)),
    ParamSpec('warn_rotational_stiffness', 0.0, 'energy well WARN when the rotational stiffness '
              'is below this; 0 disables (it scales with d^3 and depends on the grasp)',
              'N m/rad', (0.0, 1.0e6)),
) + STABILITY_INDEX_PARAMETERS + MEASUREMENT_PARAMETERS + RESIDUAL_PARAMETERS


MANIPULATION_PARAMETERS = FOLLOWED_PARAMETERS + (
    HARDWARE_ID_PARAMETER,
    ParamSpec('frame_id', contract.FRAME_ID, 'frame of the orientation goals: the '
              'gripper base frame'),
    ParamSpec('max_joint_velocity', 0.5, 'fastest joint motion of the published trajectories',
              'rad/s', (1.0e-3, 10.0)),
    ParamSpec('max_step', math.radians(0.5), 'largest joint motion between two trajectory '
              'points, each solved warm-started from the previous', 'rad',
              (1.0e-4, 0.1)),
    ParamSpec('joint_tolerance', 0.02, 'the joints follow the plan while they are within this '
              'of it, and have reached it within this of its end', 'rad',
              (1.0e-5, 1.0)),
    ParamSpec('divergence_timeout', 1.0, 'diverged when the joints are off the plan, or silent, '
              'for this long', 's', (0.01, 3600.0), rebuilds=Rebuild.WATCHDOG),
    ParamSpec('joint_state_timeout', 0.5, 'a goal is refused while the latest joint state is '
              'older than this', 's', (0.01, 3600.0)),
    ParamSpec('goal_tolerance_force', 0.5, 'a goal succeeds only when the normal force solved '
              'from the measured joints is within this of its target', 'N', (1.0e-6, 1.0e6)),
    ParamSpec('goal_tolerance_yaw', math.radians(0.1), "a goal succeeds only when the object's "
              'yaw solved from the measured joints is within this of its target', 'rad',
              (1.0e-9, math.pi)),
    ParamSpec('goal_time', 1.0, 'a goal not within its tolerances this long after its '
              "trajectory's end (plus the 0.1 s delivery allowance) is aborted", 's',
              (0.0, 3600.0)),
    ParamSpec('diagnostics_rate', 1.0, 'rate of the manipulation status on /diagnostics; it is '
              'also published at once when the state changes', 'Hz',
              (0.01, 100.0), rebuilds=Rebuild.TIMER),
)

GRIPPER_SIM_PARAMETERS = (
    # the driver's joint names, fixed at start like a driver's
    replace(MAPPING_PARAMETERS[0], read_only=True),
    replace(MAPPING_PARAMETERS[1], read_only=True),
    ParamSpec('initial_positions', [0.0, 0.0], 'driver positions of [right_joint, left_joint] '
              "at start, in the driver's units", 'rad',
              read_only=True, after='; with the default mapping and widths 0 is open, the '
                                    'fingertips just touching the object'),
    ParamSpec('joint_state_rate', 100.0, 'rate of joint_states', 'Hz', (1.0, 2000.0),
              rebuilds=Rebuild.TIMER),
    ParamSpec('extra_joints', None, 'further joints published at position 0, to imitate a '
              'whole-robot /joint_states: a list of names (default none)', read_only=True),
)

NODE_PARAMETERS = {contract.SOLVER_NODE: SOLVER_PARAMETERS,
                   contract.STABILITY_NODE: STABILITY_PARAMETERS,
                   contract.MANIPULATION_NODE: MANIPULATION_PARAMETERS,
                   contract.GRIPPER_SIM: GRIPPER_SIM_PARAMETERS}
"""Every node's parameters, by default node name."""

RENAMED = {contract.STABILITY_NODE: {'publish_rate': 'diagnostics_rate'},
           contract.MANIPULATION_NODE: {'publish_rate': 'diagnostics_rate'},
           contract.GRIPPER_SIM: {'publish_rate': 'joint_state_rate'}}
"""Old parameter names a node refuses at start-up with a hint (:func:`refuse_renamed`)."""


_TYPE_NAMES = {float: 'a double (written with a decimal point)', int: 'an integer',
               str: 'a string', bool: 'a bool', list: 'a list of doubles',
               type(None): 'a list of strings'}


def _preview(value: Any) -> str:
    return truncate(repr(value), 60)


def plain(value: Any) -> Any:
    """
    Return a parameter value as the specs hold it: an ``array.array`` as a list.

    rclpy hands double and integer arrays set through the parameter service (``ros2 param set``,
    ``ros2 param load``) over as ``array.array``, and start-up values as lists.
    """
    return value.tolist() if isinstance(value, array.array) else value


def check_value(spec: ParamSpec, value: Any) -> None:
    """
    Raise ValueError unless ``value`` has the type of ``spec``'s descriptor and is in its range.

    The type and range are enforced as rclpy enforces them (an int or a bool is not a double, a
    bool is not an integer).
    """
    kind = type(spec.default)
    value = plain(value)
    if kind is list:
        ok = isinstance(value, list) and all(type(v) is float for v in value)
    elif spec.default is None:
        ok = value is None or isinstance(value, list) and all(type(v) is str for v in value)
    else:
        ok = type(value) is kind
    if not ok:
        raise ValueError(f'{spec.name} must be {_TYPE_NAMES[kind]}, got {_preview(value)}')
    if spec.range is None:
        return
    lo, hi, *step = spec.range
    if kind is int:
        inside = lo <= value <= hi and (value - lo) % (step[0] if step else 1) == 0
        allowed = f'{lo}..{hi}' + (f' in steps of {step[0]}' if step else '')
    else:
        inside = lo <= value <= hi          # False for NaN, as in rclpy
        allowed = f'[{lo:g}, {hi:g}]'
    if not inside:
        raise ValueError(f'{spec.name} must be in {allowed}, got {_preview(value)}')


def check_values(values: dict[str, Any], specs) -> None:
    """:func:`check_value` for every spec (ValueError naming the first bad parameter)."""
    for spec in specs:
        check_value(spec, values[spec.name])


def describe_model(gripper: TwoFingerGripper, mapping: JointMapping) -> str:
    """One line: the model's parameters and the joint mapping (for the start-up log line)."""
    tip, (w, h), m = gripper.fingertip, gripper.object_offset, mapping
    return (f'model E={tip.young_modulus:g} Pa, a={tip.radius:g} m, '
            f'L={gripper.finger_length:g} m, '
            f'W_fi={gripper.finger_spacing:g} m, W_obj={gripper.object_width:g} m, object point '
            f'({w:g}, {h:g}) m; joints theta_r = {m.right_sign:+d} * ({m.right_joint!r} - '
            f'{m.right_offset:g}), theta_l = {m.left_sign:+d} * ({m.left_joint!r} - '
            f'{m.left_offset:g}) rad, accepted in [{m.min_angle:.4g}, {m.max_angle:.4g}] rad')


def declare(node, specs) -> None:
    """Declare ``specs`` on ``node`` (values from overrides / --params-file take precedence)."""
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())


def values(node, specs) -> dict[str, Any]:
    """Return the node's current values of ``specs`` (arrays as lists)."""
    return {spec.name: plain(node.get_parameter(spec.name).value) for spec in specs}


def refuse_renamed(node, node_name: str) -> None:
    """
    Raise ValueError if a start-up value (params file, ``-p``) sets a renamed parameter.

    The old names of :data:`RENAMED` would otherwise be ignored without a word. Each is
    declared for the check and undeclared again.
    """
    for old, new in RENAMED.get(node_name, {}).items():
        node.declare_parameter(old, None, ParameterDescriptor(dynamic_typing=True))
        given = node.get_parameter(old).value is not None
        node.undeclare_parameter(old)
        if given:
            raise ValueError(f'parameter {old} of {node_name} is now called {new}: rename it in '
                             'the params file or the -p argument')


_INFINITIES = {'inf': math.inf, '.inf': math.inf, '+inf': math.inf, '+.inf': math.inf,
               'infinity': math.inf, '-inf': -math.inf, '-.inf': -math.inf,
               '-infinity': -math.inf}


def infinity_for(spec: ParamSpec | None, value: Any) -> float | None:
    """
    Return the infinity a string stands for, for a double parameter (else None).

    ``ros2 param load`` of a node's own dump reads ``.inf`` back as the string ``'inf'`` (rclpy
    parses the file's values again from ``str(value)``), which a double parameter would refuse.
    """
    if spec is None or type(spec.default) is not float or not isinstance(value, str):
        return None
    return _INFINITIES.get(value.strip().lower())


def _shown(value: Any) -> str:
    return truncate(repr(plain(value)), 80)


def changes_text(before: dict[str, Any], after: dict[str, Any]) -> list[str]:
    """Return ``name: old -> new`` for every value of ``after`` that differs from ``before``."""
    return [f'{name}: {_shown(before.get(name))} -> {_shown(value)}'
            for name, value in after.items() if plain(before.get(name)) != plain(value)]


class ModelConfig(NamedTuple):
    """The gripper model and the joint mapping of the model and mapping parameters."""

    gripper: TwoFingerGripper
    mapping: JointMapping

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ModelConfig:
        """Return the model of a parameter dict; ValueError with a reason."""
        offset = list(values['object_offset'])
        if len(offset) != 2 or not all(abs(float(x)) <= MAX_OFFSET for x in offset):
            raise ValueError(truncate(f'object_offset must have 2 elements within '
                                      f'+-{MAX_OFFSET:g} m, got {offset!r}'))
        width = float(values['object_width'])
        tip = HemisphericalFingertip(radius=float(values['fingertip_radius']),
                                     young_modulus=float(values['young_modulus']))
        gripper = TwoFingerGripper(tip, finger_length=float(values['finger_length']),
                                   finger_spacing=float(values['finger_spacing']),
                                   object_width=width,
                                   object_offset=(0.5 * width + float(offset[0]),
                                                  float(offset[1])))
        mapping = JointMapping(right_joint=str(values['right_joint']),
                               left_joint=str(values['left_joint']),
                               right_sign=int(values['right_sign']),
                               left_sign=int(values['left_sign']),
                               right_offset=float(values['right_offset']),
                               left_offset=float(values['left_offset']),
                               min_angle=float(values['min_angle']),
                               max_angle=float(values['max_angle']))
        return cls(gripper, mapping)


def gripper_model_message(values: dict[str, Any], solver_node: str):
    """
    Return the softfinger_msgs/GripperModel of the followed parameters in ``values``.

    ``solver_node``: the publisher's fully qualified name. The fields are the parameters of
    the same names, exactly (doubles as doubles, the signs as int8).
    """
    msg = GripperModel(solver_node=solver_node)
    for name in FOLLOWED_NAMES:
        value = plain(values[name])
        setattr(msg, name, [float(v) for v in value] if name == 'object_offset' else value)
    return msg


def followed_from_model(msg) -> dict[str, Any]:
    """
    Return the followed parameters' values out of a softfinger_msgs/GripperModel.

    ValueError with a reason if they fail the parameters' or the model's checks.
    """
    out = {}
    for name in FOLLOWED_NAMES:
        value = getattr(msg, name)
        kind = type(_FOLLOWED_SPECS[name].default)
        out[name] = [float(v) for v in value] if kind is list else kind(value)
    check_values(out, FOLLOWED_PARAMETERS)
    ModelConfig.from_values(out)
    return out


_FOLLOWED_SPECS = {spec.name: spec for spec in MODEL_PARAMETERS + MAPPING_PARAMETERS}
