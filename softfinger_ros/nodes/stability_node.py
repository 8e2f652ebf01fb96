# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
stability_node: the grasp's stability as diagnostic_msgs/DiagnosticArray on /diagnostics.

    ros2 run softfinger_ros stability_node --ros-args --params-file config/softfinger.yaml

Subscribes ``grasp_state`` (softfinger_msgs/GraspState: solver_node's whole solved state of
every solved input, :func:`~softfinger_ros.logic.grasp_state_message.state_from_message`; it
never re-solves nor recomputes), ``gripper_model`` and ``solver_status``. Every
1/``diagnostics_rate`` s it runs its diagnostic tasks and publishes one status per task, named
``"<node>: <task>"`` (``<node>`` the fully qualified name without its leading slash,
``gripper/stability_node`` in ``/gripper``: two grippers' statuses differ): ``energy well``,
``solver`` and the four stability-index families ``contact stiffness``, ``slip/roll``,
``manipulability``, ``generable wrench`` (:mod:`softfinger_ros.logic.stability_statuses`;
the last one rate-limited by ``wrench_period``) and ``model residual``: the solver's predictions
(from ``grasp_state``) against the measurements on the optional topics ``pose_topic``
(geometry_msgs/PoseStamped), ``right_wrench_topic`` and ``left_wrench_topic``
(geometry_msgs/WrenchStamped) and the joint_states' efforts (``use_effort``; ``joint_states``,
best effort, is read only for this: the inputs' stamps and measured efforts), by
:class:`~softfinger_ros.logic.residual_status.ResidualMonitor`. More status families plug in with
:meth:`StabilityNode.add_task` (see :mod:`softfinger_ros.logic.status_reporting`).

I/O: the measurement topics and ``joint_states`` are taken as CDR bytes and decoded with
:mod:`softfinger_ros.io.cdr` (and ``joint_states`` not at all without a measurement);
``grasp_state``, ``gripper_model`` and ``solver_status`` are message subscriptions.

The model and the joint mapping follow solver_node's (:mod:`.model_follower`): its
``gripper_model`` is applied as it arrives, and ``ros2 param set`` of them here is refused. A
``solver_status`` naming another model waits (at most ``MODEL_WAIT``) for that model's
``gripper_model``, which travels on its own topic, so a change is never reported as a mismatch.
The publish timer, ``stale_timeout``, ``wrench_period`` and the residual window run on the node's
clock (with ``use_sim_time``, /clock's time). A tick more than half a ``stale_timeout`` late
publishes nothing: the node was held up, and its queue is read before the next tick.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from softfinger_msgs.msg import GraspState as GraspStateMsg
from softfinger_ros import contract
from softfinger_ros.core.gripper import GraspState
from softfinger_ros.core.stability import wrench_space
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.io import cdr
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.grasp_state_message import state_from_message
from softfinger_ros.logic.measurements import predicted_observables
from softfinger_ros.logic.node_configs import StabilityConfig
from softfinger_ros.logic.parameter_specs import Rebuild
from softfinger_ros.logic.residual_status import RESIDUAL_STATUS_NAME, ResidualMonitor
from softfinger_ros.logic.solver_pipeline import (InputCase, INPUTS_RECEIVED as INPUTS_KEY,
                                                  model_signature)
from softfinger_ros.logic.solver_statuses import (energy_well_check, ENERGY_WELL_STATUS_NAME,
                                                  MODEL_KEY,
                                                  SOLVER_STATUS_NAME, SolverStatusCheck)
from softfinger_ros.logic.stability_statuses import stability_family_checks
from softfinger_ros.logic.status_reporting import (EvaluationContext, LateTicks, StatusCheck,
                                                   StatusReporter)
from softfinger_ros.nodes.model_follower import ModelFollower
from softfinger_ros.nodes.rclpy_qos import rclpy_qos
from softfinger_ros.nodes.runtime import node_label, restart_timer, run_node, startup_line


INPUT_DEPTH = 1000   # per topic: a burst of 0.3 s at 3 kHz waits here instead of being dropped
GRASP_STATE_QOS = rclpy_qos(contract.GRASP_STATE_IN.with_depth(INPUT_DEPTH))
MEASUREMENT_QOS = rclpy_qos(contract.MEASUREMENTS_IN)
DIAGNOSTICS_QOS = rclpy_qos(contract.DIAGNOSTICS_QOS)
STATUS_QOS = rclpy_qos(contract.SOLVER_STATUS_QOS)
OTHER_JOINTS_KEY = InputCase.OTHER_JOINTS.value
# [s] a solver_status of another model waits at most this long for that model's gripper_model
# (two topics: either may arrive first), so the node never reports a mismatch it is about to end
MODEL_WAIT = 3.0


def _decoding(decode, on_msg):
    """
    Return a raw-subscription callback that calls ``on_msg(decode(data))``.

    Undecodable data is dropped, as the middleware would drop it on a message subscription.
    """
    def on_data(data: bytes) -> None:
        try:
            msg = decode(data)
        except cdr.CdrError:
            return
        on_msg(msg)
    return on_data


class StabilityNode(Node):
    def __init__(self, node_name: str = contract.STABILITY_NODE, **kwargs):
        super().__init__(node_name, **kwargs)
        # now, not in the first evaluation, which would hold the diagnostics timer up meanwhile
        wrench_space.import_solvers()
        parameter_specs.refuse_renamed(self, contract.STABILITY_NODE)
        parameter_specs.declare(self, StabilityConfig.SPECS)
        self._configure(StabilityConfig.from_values(
            parameter_specs.values(self, StabilityConfig.SPECS)))
        self.follower = ModelFollower(self)
        self.add_pre_set_parameters_callback(self._infinities_as_doubles)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.latest: tuple[GraspState, int] | None = None    # the last grasp_state, its stamp
        self.solver_values: dict[str, str] = {}
        self._last_life = -float('inf')     # node time [s] the solver last showed progress
        self._inputs_seen: int | None = None
        self._held: DiagnosticArray | None = None   # a solver_status waiting for its model
        self._held_since = 0.0                      # since when [s, monotonic]
        self.updater = StatusReporter(node_label(self), self.config.hardware_id, clock=self._now)
        self._solver_task = SolverStatusCheck(model_signature(self.gripper, self.mapping))
        self.add_task(StatusCheck(ENERGY_WELL_STATUS_NAME, energy_well_check))
        self.add_task(StatusCheck(SOLVER_STATUS_NAME, self._solver_task, needs_state=False))
        for task in stability_family_checks(self.family_config):
            self.add_task(task)
        self.add_task(self._residual_task())

        self.diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, DIAGNOSTICS_QOS)
        subscriptions = [
            self.create_subscription(GraspStateMsg, contract.GRASP_STATE, self._on_grasp_state,
                                     GRASP_STATE_QOS),
            self.follower.subscription,
            self.create_subscription(DiagnosticArray, contract.SOLVER_STATUS,
                                     self._on_solver_status, STATUS_QOS)]
        subscriptions.append(self.create_subscription(     # for the model residual only
            JointState, contract.JOINT_STATES, self._on_serialized_joint_state,
            rclpy_qos(contract.JOINT_STATES_IN.with_depth(INPUT_DEPTH)), raw=True))
        for topic, (source, finger) in self.residuals.config.topics.items():
            msg_type, decode = ((PoseStamped, cdr.decode_pose_stamped) if source == 'pose'
                                else (WrenchStamped, cdr.decode_wrench_stamped))
            on_msg = ((lambda msg: self.residuals.add_pose(msg)) if source == 'pose' else
                      (lambda msg, f=finger: self.residuals.add_wrench(msg, f)))
            subscriptions.append(self.create_subscription(
                msg_type, topic, _decoding(decode, on_msg), MEASUREMENT_QOS, raw=True))
        self._late_ticks = LateTicks()
        self._timer = self.create_timer(self.config.diagnostics_period, self.publish_diagnostics)
        self.get_logger().info(startup_line(
            parameter_specs.describe_model(self.gripper, self.mapping), subscriptions,
            [self.diag_pub]))

    # -- configuration ----------------------------------------------------------------------
    def _configure(self, config: StabilityConfig) -> None:
        """Take a new config: a new residual monitor of its measurements."""
        self.config = config
        self.residuals = ResidualMonitor(config.measurements, config.residual_thresholds,
                                         clock=self._now_ns)

    @property
    def gripper(self):
        """Return the gripper model in use (solver_node's, once heard)."""
        return self.config.model.gripper

    @property
    def mapping(self):
        """Return the joint mapping in use."""
        return self.config.model.mapping

    @property
    def family_config(self):
        """Return the config of the four stability-index statuses."""
        return self.config.family

    def _infinities_as_doubles(self, parameters: list[Parameter]) -> list[Parameter]:
        """Take ``'inf'`` (rclpy's load of a dumped ``.inf``) as the double it stands for."""
        specs = {spec.name: spec for spec in StabilityConfig.SPECS}
        out = []
        for p in parameters:
            infinity = parameter_specs.infinity_for(specs.get(p.name), p.value)
            out.append(p if infinity is None else Parameter(p.name, value=infinity))
        return out

    def _on_set_parameters(self, changes) -> SetParametersResult:
        refusal = self.follower.refusal(changes)
        if refusal:
            return SetParametersResult(successful=False, reason=refusal)
        try:
            config = self.config.with_changes(changes)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=truncate(str(error)))
        old = self.config
        self._configure(config)
        self.follower.log_changes(old.values, config.values)
        rebuilds = config.rebuilds(old)
        self.updater.replace([*stability_family_checks(config.family), self._residual_task()])
        if Rebuild.MODEL in rebuilds and config.model != old.model:
            # the last state belongs to the solver's old model; not so when this node adopts
            # the solver's model at first: it is the solver's output of that model
            if not self.follower.adopting:
                self.latest = None
            self._solver_task.signature = model_signature(self.gripper, self.mapping)
        self.updater.hardware_id = config.hardware_id
        if Rebuild.TIMER in rebuilds:
            restart_timer(self._timer, round(config.diagnostics_period * 1e9))
        return SetParametersResult(successful=True)

    def _residual_task(self) -> StatusCheck:
        """Return the model residual status of the current monitor (OK without measurements)."""
        return StatusCheck(RESIDUAL_STATUS_NAME, self.residuals.check, needs_state=False)

    def add_task(self, task: StatusCheck) -> None:
        """Plug in a status family: ``task.run(ctx: EvaluationContext) -> CheckReport``."""
        self.updater.add(task)

    def _now_ns(self) -> int:
        """Return the node's clock [ns]: ROS time, so /clock's under ``use_sim_time``."""
        return self.get_clock().now().nanoseconds

    def _now(self) -> float:
        """Return the node's clock [s]: staleness and the statuses' periods run on it."""
        return self._now_ns() * 1e-9

    # -- input ------------------------------------------------------------------------------
    def _alive(self) -> None:
        self._last_life = self._now()

    def _on_serialized_joint_state(self, data: bytes) -> None:
        if self.residuals.configured:       # not even decoded without measurements
            try:
                msg = cdr.decode_joint_state(data)
            except cdr.CdrError:
                return
            self.residuals.add_joint_state(msg, self.mapping)

    def _on_grasp_state(self, msg: GraspStateMsg) -> None:
        """Take a solved state: a sign of life, and a prediction to compare with."""
        try:
            state, stamp_ns = state_from_message(msg)
        except ValueError as error:
            self.get_logger().error(truncate(f'dropped a grasp_state message: {error}'),
                                    throttle_duration_sec=5.0)
            return
        self.latest = state, stamp_ns
        self._alive()
        if self.residuals.configured:
            self.residuals.add_prediction(
                stamp_ns, predicted_observables(self.gripper, self.mapping, state))

    def _on_solver_status(self, msg: DiagnosticArray) -> None:
        if not msg.status:
            return
        values = {kv.key: kv.value for kv in msg.status[0].values}
        if self._model_on_its_way(values.get(MODEL_KEY)):
            now = time.monotonic()
            if self._held is None:
                self._held_since = now
            if now - self._held_since < MODEL_WAIT:
                self._held = msg        # taken again at the next evaluation
                return
        self._held = None
        self.solver_values = values
        try:    # messages for other joints only are no sign that the gripper's driver is alive
            inputs = int(values.get(INPUTS_KEY, '0')) - int(values.get(OTHER_JOINTS_KEY, '0'))
        except ValueError:
            return
        if self._inputs_seen is not None and inputs != self._inputs_seen:
            self._alive()    # inputs arrive even if none of them gives an output
        self._inputs_seen = inputs

    def _model_on_its_way(self, signature: str | None) -> bool:
        """Return whether solver_status names another model whose gripper_model is yet to come."""
        if (signature is None or signature == self._solver_task.signature
                or not self.follower.subscription.get_publisher_count()):
            return False
        received = self.follower.received
        if received is None:
            return True
        try:
            gripper, mapping = parameter_specs.ModelConfig.from_values(
                parameter_specs.followed_from_model(received))
        except (ValueError, TypeError):
            return False
        return model_signature(gripper, mapping) != signature

    # -- evaluation -------------------------------------------------------------------------
    def current_state(self) -> tuple[GraspState | None, int | None]:
        """Return the state to evaluate: the latest grasp_state's, with its stamp [ns]."""
        return self.latest if self.latest is not None else (None, None)

    def evaluation_context(self) -> EvaluationContext:
        if self._held is not None:
            self._on_solver_status(self._held)
        state, stamp_ns = self.current_state()
        now = self._now()
        if now < self._last_life:       # the clock went back (sim time): silence from there
            self._last_life = now
        silence = now - self._last_life
        return EvaluationContext(gripper=self.gripper, state=state, stamp_ns=stamp_ns,
                                 solver=dict(self.solver_values),
                                 stale=silence > self.config.stale_timeout, silence=silence,
                                 thresholds=self.config.energy_well)

    def evaluate(self) -> DiagnosticArray:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = self.updater.evaluate(self.evaluation_context())
        return msg

    def publish_diagnostics(self) -> None:
        """Publish the statuses, unless this tick finds the node held up (:class:`LateTicks`)."""
        if self._late_ticks.passes_over(self._now(), self.config.diagnostics_period,
                                        0.5 * self.config.stale_timeout):
            return
        self.diag_pub.publish(self.evaluate())


def main(args=None) -> None:
    run_node(StabilityNode, args)


if __name__ == '__main__':
    main()
