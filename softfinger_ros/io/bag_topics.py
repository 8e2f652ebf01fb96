# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Where a bag keeps the nodes' topics: found by type and name in any namespace.

So recordings of a namespaced set-up (``__ns:=/gripper``: ``/gripper/object_pose`` ...) read
like root ones. The solver node's topics are relative (they follow ``__ns``); ``/diagnostics``
is absolute (REP-107). No rclpy.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

from softfinger_ros import contract
from softfinger_ros.io import msg_schemas
from softfinger_ros.io.bag_reader import BagError, Channel


SOLVER_TOPICS = {contract.OBJECT_POSE: msg_schemas.POSE_STAMPED,
                 contract.FINGERTIP_DISPLACEMENTS: msg_schemas.JOINT_STATE,
                 contract.POTENTIAL_ENERGY: msg_schemas.FLOAT64,
                 contract.SOLVER_STATUS: msg_schemas.DIAGNOSTIC_ARRAY}
DIAGNOSTICS = contract.DIAGNOSTICS


def namespace_prefix(namespace: str) -> str:
    """``gripper``, ``/gripper`` or ``/gripper/`` -> ``/gripper/``; ``/`` or ``''`` -> ``/``."""
    inner = namespace.strip('/')
    return f'/{inner}/' if inner else '/'


# what makes a namespace the solver's: these together (a camera's object_pose alone does not)
SOLVER_SET = (contract.FINGERTIP_DISPLACEMENTS, contract.POTENTIAL_ENERGY)


def solver_namespaces(channels: Iterable[Channel]) -> dict[str, dict[str, str]]:
    """
    Namespace prefix -> {name: topic} of every namespace with the solver node's set of topics.

    A namespace is the solver's when it holds fingertip_displacements and potential_energy of
    their types (the solver publishes both for every input it solves); its object_pose and
    solver_status are taken with them. ``/camera/object_pose`` alone is no solver.
    """
    return {prefix: topics for prefix, topics in _by_namespace(channels).items()
            if all(name in topics for name in SOLVER_SET)}


def _by_namespace(channels: Iterable[Channel]) -> dict[str, dict[str, str]]:
    """Namespace prefix -> {name: topic} of every topic with a solver topic's name and type."""
    found: dict[str, dict[str, str]] = {}
    for topic, type_name in sorted({(c.topic, c.type_name) for c in channels}):
        head, _, name = topic.rpartition('/')
        if SOLVER_TOPICS.get(name) == type_name:
            found.setdefault(head + '/', {})[name] = topic
    return found


def solver_topics(channels: Iterable[Channel], namespace: str | None = None,
                  path: str | Path = '') -> tuple[str, dict[str, str]]:
    """
    Return (namespace prefix, name -> topic) of the solver node's topics in a bag.

    They are matched by name and type: in ``namespace`` if given, else in the one namespace that
    has the solver's set of them (:func:`solver_namespaces`; BagError naming them when several
    do: two grippers need ``--namespace``).
    ``diagnostics`` maps to ``/diagnostics`` when the bag has it. Names the bag lacks are absent.
    """
    channels = list(channels)
    found = solver_namespaces(channels)
    if namespace is not None:           # the user's choice: whatever solver topics it has
        prefix = namespace_prefix(namespace)
        topics = _by_namespace(channels).get(prefix, {})
    elif len(found) > 1:
        raise BagError(f'{path}: solver topics in several namespaces '
                       f"({', '.join(sorted(found))}): choose one with --namespace")
    else:
        prefix, topics = next(iter(found.items()), ('/', {}))
    topics = dict(topics)
    if any((c.topic, c.type_name) == (DIAGNOSTICS, msg_schemas.DIAGNOSTIC_ARRAY)
           for c in channels):
        topics['diagnostics'] = DIAGNOSTICS
    return prefix, topics
