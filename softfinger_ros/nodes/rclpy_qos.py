# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Rclpy QoS from the contract's data and back; message classes.

Used by the nodes, play and record.
"""
from __future__ import annotations

import importlib

from rclpy.duration import Duration, Infinite
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from softfinger_ros.contract import INFINITE, QosSpec, UNSPECIFIED


PLAYBACK_DEPTH = 1000    # keep_last depth of the player's publishers (it never affects matching):
# reliable subscribers may lag this far behind without losing a message


def message_class(type_name: str):
    """
    Return the rclpy message class of ``pkg/msg/Type``.

    ImportError/AttributeError if it is not installed.
    """
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _pair(duration: Duration) -> tuple[int, int]:
    ns = duration.nanoseconds
    return INFINITE if ns >= Infinite.nanoseconds else divmod(ns, 1_000_000_000)


def offered_profile(qos: QoSProfile) -> QosSpec:
    """Return a discovered publisher's QoS (``TopicEndpointInfo.qos_profile``) as bag metadata."""
    return QosSpec(history=qos.history.name.lower(), depth=qos.depth,
                   reliability=qos.reliability.name.lower(),
                   durability=qos.durability.name.lower(),
                   deadline=_pair(qos.deadline), lifespan=_pair(qos.lifespan),
                   liveliness=qos.liveliness.name.lower(),
                   liveliness_lease_duration=_pair(qos.liveliness_lease_duration),
                   avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def _duration(pair: tuple[int, int]) -> Duration | None:
    """
    Return ``pair`` as a Duration.

    None for 'infinite' or 'unspecified' (leave the rmw default).
    """
    if pair in (INFINITE, UNSPECIFIED):
        return None
    return Duration(seconds=pair[0], nanoseconds=pair[1])


def rclpy_qos(profile: QosSpec, depth: int | None = None) -> QoSProfile:
    """
    Return the rclpy QoS of a bag profile (keep_last, ``depth`` or the profile's).

    Policies that rclpy cannot request ('unknown', 'system_default', infinite or unspecified
    durations) are left at rclpy's defaults.
    """
    qos = QoSProfile(depth=profile.depth if depth is None else depth,
                     history=HistoryPolicy.KEEP_LAST)
    p = profile
    if p.reliability in ('reliable', 'best_effort'):
        qos.reliability = ReliabilityPolicy[p.reliability.upper()]
    if p.durability in ('volatile', 'transient_local'):
        qos.durability = DurabilityPolicy[p.durability.upper()]
    if p.liveliness in ('automatic', 'manual_by_topic'):
        qos.liveliness = LivelinessPolicy[p.liveliness.upper()]
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        value = _duration(getattr(p, name))
        if value is not None:
            setattr(qos, name, value)
    return qos


def playback_qos(profiles: list[QosSpec]) -> QoSProfile:
    """
    Return the publisher QoS for replaying a topic, as rosbag2's player adapts it.

    The recorded offer when all recorded publishers offered the same compatibility policies,
    else the default (reliable, volatile); keep_last history either way.
    """
    compat = {(p.reliability, p.durability, p.deadline, p.liveliness, p.liveliness_lease_duration)
              for p in profiles}
    if len(compat) != 1:
        return QoSProfile(depth=PLAYBACK_DEPTH, history=HistoryPolicy.KEEP_LAST)
    return rclpy_qos(profiles[0], depth=PLAYBACK_DEPTH)


def recording_qos(offers: list[QoSProfile], depth: int = 1000) -> QoSProfile:
    """
    Return rosbag2's request for a topic.

    Reliable only if every publisher offers reliable, transient local only if every publisher
    offers it (so it matches them all).
    """
    qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
    if offers and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers):
        qos.reliability = ReliabilityPolicy.RELIABLE
    if offers and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos
