# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Each node's configuration: one frozen dataclass, built from and checked against its parameters.

``XConfig.from_values(values)`` checks ``values`` (a node's parameter values, as
:func:`~.parameter_specs.values` gives them) against the node's table of
:class:`~.parameter_specs.ParamSpec` and builds every object the node uses; ValueError with the
reason for a value the node refuses, so a node validates a run-time change by building its new
config (``config.with_changes(changes)``) before it accepts the change. ``new.rebuilds(old)``
says what the change from ``old`` rebuilds (the union of the changed specs'
:class:`~.parameter_specs.Rebuild`). The per-concern configs
(:class:`~.parameter_specs.ModelConfig`,
:class:`~softfinger_ros.core.grasp_markers.MarkerStyle`,
:class:`~.measurements.MeasurementConfig`, :class:`~.residual_status.ResidualThresholds`,
:class:`~.stability_statuses.FamilyConfig`, :class:`~.manipulation_loop.LoopSettings`) are
members.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, ClassVar, Mapping, TypeVar

from softfinger_ros.core.grasp_markers import MarkerStyle
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.manipulation_loop import LoopSettings
from softfinger_ros.logic.measurements import MeasurementConfig
from softfinger_ros.logic.parameter_specs import ModelConfig, ParamSpec, plain, Rebuild
from softfinger_ros.logic.residual_status import ResidualThresholds
from softfinger_ros.logic.solver_statuses import EnergyWellThresholds
from softfinger_ros.logic.stability_statuses import FamilyConfig


C = TypeVar('C', bound='NodeConfig')


@dataclass(frozen=True)
class NodeConfig:
    """The pattern of every node's config: :meth:`from_values`, :meth:`rebuilds`."""

    SPECS: ClassVar[tuple[ParamSpec, ...]] = ()
    values: Mapping[str, Any] = field(default_factory=dict, kw_only=True, repr=False,
                                      compare=False)
    """The parameter values it was built from (arrays as lists)."""

    @classmethod
    def from_values(cls: type[C], values: Mapping[str, Any]) -> C:
        """Return the config of a node's parameter values; ValueError with the reason."""
        values = {spec.name: plain(values[spec.name]) for spec in cls.SPECS}
        parameter_specs.check_values(values, cls.SPECS)
        return cls._build(values)

    @classmethod
    def _build(cls: type[C], values: dict[str, Any]) -> C:
        raise NotImplementedError

    def with_changes(self: C, changes) -> C:
        """
        Return the config of this one's values with ``changes`` applied; ValueError.

        ``changes``: rclpy Parameters (``name``, ``value``) of a set-parameters callback;
        names this config has no spec for are left out, as rclpy's own ones.
        """
        values = dict(self.values)
        for p in changes:
            if p.name in values:
                values[p.name] = plain(p.value)
        return self.from_values(values)

    def rebuilds(self, old: NodeConfig) -> Rebuild:
        """Return what changing from ``old`` to this config rebuilds; NOTHING for no change."""
        out = Rebuild.NOTHING
        for spec in self.SPECS:
            if self.values[spec.name] != old.values[spec.name]:
                out |= spec.rebuilds
        return out


def _marker_style(values: Mapping[str, Any]) -> MarkerStyle:
    """Return the display sizes of grasp_markers; ValueError with a reason."""
    return MarkerStyle(object_height=float(values['object_height']),
                       object_depth=float(values['object_depth']))


def _marker_period_ns(values: Mapping[str, Any]) -> int:
    """1 / marker_rate [ns]; 0 = markers off; ValueError for a negative or non-finite rate."""
    rate = float(values['marker_rate'])
    if not (math.isfinite(rate) and rate >= 0.0):
        raise ValueError(f'marker_rate must be a finite rate >= 0 [Hz], got {rate!r}')
    return round(1e9 / rate) if rate > 0.0 else 0


def _nonempty_frame(values: Mapping[str, Any]) -> str:
    if not values['frame_id']:
        raise ValueError('frame_id must not be empty')
    return values['frame_id']


@dataclass(frozen=True)
class _FramedModelConfig(NodeConfig):
    """The model, the frame of a node's outputs or goals, and its statuses' hardware_id."""

    model: ModelConfig
    frame_id: str
    hardware_id: str


@dataclass(frozen=True)
class SolverConfig(_FramedModelConfig):
    """solver_node's parameters (also ``softfinger process``'s checks of them)."""

    SPECS = parameter_specs.SOLVER_PARAMETERS
    status_period: float            # [s]
    marker_style: MarkerStyle
    marker_period_ns: int           # 0: markers off
    tf_child: str | None            # the object's frame on /tf; None while publish_tf is off
    input_queue_depth: int

    @classmethod
    def _build(cls, values):
        model = ModelConfig.from_values(values)
        frame_id = _nonempty_frame(values)
        marker_style = _marker_style(values)
        marker_period_ns = _marker_period_ns(values)
        child = values['object_frame_id']
        if not child or child == frame_id:
            raise ValueError(truncate(f'object_frame_id must not be empty nor frame_id '
                                      f'({frame_id!r}): tf2 refuses a frame as its own child, '
                                      f'got {child!r}'))
        return cls(model=model, frame_id=frame_id, hardware_id=values['hardware_id'],
                   status_period=values['status_period'], marker_style=marker_style,
                   marker_period_ns=marker_period_ns,
                   tf_child=child if values['publish_tf'] else None,
                   input_queue_depth=values['input_queue_depth'], values=values)


@dataclass(frozen=True)
class StabilityConfig(NodeConfig):
    """stability_node's parameters."""

    SPECS = parameter_specs.STABILITY_PARAMETERS
    model: ModelConfig
    hardware_id: str
    diagnostics_period: float       # [s]
    stale_timeout: float            # [s]
    energy_well: EnergyWellThresholds
    family: FamilyConfig
    measurements: MeasurementConfig
    residual_thresholds: ResidualThresholds

    @classmethod
    def _build(cls, values):
        return cls(model=ModelConfig.from_values(values), family=FamilyConfig.from_values(values),
                   measurements=MeasurementConfig.from_values(values),
                   residual_thresholds=ResidualThresholds.from_values(values),
                   hardware_id=values['hardware_id'],
                   diagnostics_period=1.0 / values['diagnostics_rate'],
                   stale_timeout=float(values['stale_timeout']),
                   energy_well=EnergyWellThresholds(values['warn_depth_margin_ratio'],
                                                    values['warn_tilt_margin'],
                                                    values['warn_rotational_stiffness']),
                   values=values)


WATCHDOG_PERIOD = 0.02    # [s] manipulation_node judges finished plans, silence, divergence


@dataclass(frozen=True)
class ManipulationConfig(_FramedModelConfig):
    """manipulation_node's parameters."""

    SPECS = parameter_specs.MANIPULATION_PARAMETERS
    settings: LoopSettings
    diagnostics_period: float       # [s]
    watchdog_period: float          # [s] at most WATCHDOG_PERIOD, a quarter of divergence_timeout

    @classmethod
    def _build(cls, values):
        model = ModelConfig.from_values(values)
        settings = LoopSettings(**{name: float(values[name])
                                   for name in LoopSettings.__dataclass_fields__})
        return cls(model=model, frame_id=_nonempty_frame(values),
                   hardware_id=values['hardware_id'], settings=settings,
                   diagnostics_period=1.0 / values['diagnostics_rate'],
                   watchdog_period=min(WATCHDOG_PERIOD, values['divergence_timeout'] / 4),
                   values=values)

    @property
    def angle_limits(self) -> tuple[float, float]:
        """Return the mapping's (min_angle, max_angle) [rad]: the planner's limits."""
        return self.model.mapping.min_angle, self.model.mapping.max_angle


@dataclass(frozen=True)
class GripperSimConfig(NodeConfig):
    """gripper_sim's parameters."""

    SPECS = parameter_specs.GRIPPER_SIM_PARAMETERS
    joints: tuple[str, ...]         # right_joint, left_joint, the extra joints
    initial_positions: tuple[float, float]
    joint_state_period: float       # [s]

    @classmethod
    def _build(cls, values):
        joints = (values['right_joint'], values['left_joint'], *(values['extra_joints'] or []))
        if len(set(joints)) != len(joints) or not all(joints):
            raise ValueError(f'joint names must be distinct and non-empty, got {list(joints)}')
        initial = list(values['initial_positions'])
        if len(initial) != 2 or not all(math.isfinite(p) for p in initial):
            raise ValueError(f'initial_positions must be 2 finite positions, got {initial}')
        return cls(joints=joints, initial_positions=(initial[0], initial[1]),
                   joint_state_period=1.0 / values['joint_state_rate'], values=values)
