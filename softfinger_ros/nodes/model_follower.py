# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The model and joint mapping of stability_node and manipulation_node follow solver_node's.

solver_node publishes its model and mapping parameters as softfinger_msgs/GripperModel on
``gripper_model``, latched (:data:`~softfinger_ros.contract.GRIPPER_MODEL_QOS`;
:func:`~softfinger_ros.logic.parameter_specs.gripper_model_message`). A follower declares the
same parameters (:data:`~softfinger_ros.logic.parameter_specs.FOLLOWED_PARAMETERS`), uses its
own values until it hears solver_node, then sets them to solver_node's through its own parameter
interface (so ``ros2 param get`` shows what it uses and ``/parameter_events`` tells; the node logs
each ``name: old -> new (following ...)``, as a warning when its start-up values differed). From
then on a user's change of one of them is refused with a reason that names solver_node; setting
the value it already has (``ros2 param load`` of a dump) is accepted.
"""
from __future__ import annotations

from rclpy.parameter import Parameter
from softfinger_msgs.msg import GripperModel
from softfinger_ros import contract
from softfinger_ros.core.text_limits import truncate
from softfinger_ros.logic import parameter_specs
from softfinger_ros.nodes.rclpy_qos import rclpy_qos


class ModelFollower:
    """
    Apply solver_node's model to ``node`` (see the module doc).

    It subscribes ``model_topic`` (``gripper_model``) itself: :attr:`subscription`.
    """

    def __init__(self, node, model_topic: str = contract.GRIPPER_MODEL):
        self.node = node
        self.model_topic = node.resolve_topic_name(model_topic)
        self.solver = ''                     # fully qualified name of the followed solver_node
        self.model: GripperModel | None = None   # the last one applied or already in use
        self.received: GripperModel | None = None    # the last one received
        self._applying: str | bool = False   # 'first' / 'again' while applying the solver's
        self.subscription = node.create_subscription(
            GripperModel, model_topic, self.on_model, rclpy_qos(contract.GRIPPER_MODEL_QOS))

    @property
    def adopting(self) -> bool:
        """Return whether the node replaces its start-up values by the solver's, at first."""
        return self._applying == 'first'

    @property
    def following(self) -> bool:
        """Return whether solver_node's values have been applied."""
        return bool(self.solver)

    def refusal(self, changes) -> str:
        """Return why a user's ``changes`` must be refused ('' if they may be applied)."""
        if self._applying or not self.following:
            return ''
        for p in changes:
            if p.name in parameter_specs.FOLLOWED_NAMES and parameter_specs.plain(
                    p.value) != parameter_specs.plain(self.node.get_parameter(p.name).value):
                return truncate(f'{p.name} follows {self.solver} (the model is set on '
                                f'solver_node only): ros2 param set {self.solver} {p.name} ...')
        return ''

    def on_model(self, msg: GripperModel) -> None:
        """Apply the values of one GripperModel, if they differ from the node's."""
        logger = self.node.get_logger()
        self.received = msg
        try:
            followed = parameter_specs.followed_from_model(msg)
        except (ValueError, TypeError) as error:
            logger.error(truncate(f'cannot follow {self.model_topic}: {error}'),
                         throttle_duration_sec=5.0)
            return
        solver = msg.solver_node or self.model_topic
        current = parameter_specs.values(self.node, parameter_specs.FOLLOWED_PARAMETERS)
        changes = [Parameter(name, value=value) for name, value in followed.items()
                   if parameter_specs.plain(current[name]) != value]
        first = not self.following
        self.solver = solver
        if not changes:
            self.model = msg
            if first:
                logger.info(f'the model and joint mapping follow {solver}')
            return
        self._applying = 'first' if first else 'again'
        try:
            result = self.node.set_parameters_atomically(changes)
        finally:
            self._applying = False
        if result.successful:
            self.model = msg
        else:
            logger.error(truncate(f'cannot follow {solver}: {result.reason}'))

    def log_changes(self, before: dict, after: dict) -> None:
        """
        Log ``name: old -> new`` for every change the node accepts.

        While following, with the solver's name, as a warning the first time (the node's
        start-up values were not solver_node's).
        """
        logger = self.node.get_logger()
        suffix = f' (following {self.solver})' if self._applying else ''
        for line in parameter_specs.changes_text(before, after):
            if self.adopting:     # rclpy: one severity per call site
                logger.warning(line + suffix)
            else:
                logger.info(line + suffix)
