# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
QoS profiles as rosbag2 (Jazzy, metadata version 9) stores them: a YAML sequence of maps.

The channel metadata ``offered_qos_profiles`` and the ``rosbag2`` metadata record both hold what
each recorded publisher offered, e.g. (yaml-cpp's block style, as ``YAML::Dump`` writes it)::

    - history: unknown
      depth: 0
      reliability: reliable
      durability: volatile
      deadline:
        sec: 9223372036
        nsec: 854775807
      ...
      avoid_ros_namespace_conventions: false

Policies are the lower-case names of rmw's ``*_to_str`` (``keep_last``, ``best_effort``,
``transient_local`` ...); older bags (version <= 8) store them as integers, which are read too.
"""
from __future__ import annotations

import math

from softfinger_ros.contract import INFINITE, QosSpec
from softfinger_ros.io.bounded_input import load_yaml
import yaml


HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
MAX_DEPTH = 8     # [levels] of the YAML: a list of maps of durations needs 3


def _profile_items(profiles: list[QosSpec]) -> list[dict]:
    """Return the profiles as rosbag2's maps, in its key order (durations as sec and nsec)."""
    return [{'history': p.history, 'depth': p.depth, 'reliability': p.reliability,
             'durability': p.durability, 'deadline': _sec_nsec(p.deadline),
             'lifespan': _sec_nsec(p.lifespan), 'liveliness': p.liveliness,
             'liveliness_lease_duration': _sec_nsec(p.liveliness_lease_duration),
             'avoid_ros_namespace_conventions': bool(p.avoid_ros_namespace_conventions)}
            for p in profiles]


def _sec_nsec(duration: tuple[int, int]) -> dict[str, int]:
    sec, nsec = duration
    return {'sec': int(sec), 'nsec': int(nsec)}


def dump_profiles(profiles: list[QosSpec], indent: str = '') -> str:
    """
    Return the ``offered_qos_profiles`` YAML text (no trailing newline, like ``YAML::Dump``).

    ``yaml.safe_dump``'s block style is yaml-cpp's for a sequence of maps; ``indent`` goes before
    every line (the sequence nested in metadata.yaml).
    """
    if not profiles:
        return '[]'
    text = yaml.safe_dump(_profile_items(profiles), default_flow_style=False, sort_keys=False,
                          width=math.inf)
    return '\n'.join(indent + line for line in text.rstrip('\n').split('\n'))


def _policy(value, names: tuple[str, ...], what: str) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise ValueError(f'bad {what} policy {value!r}')
    if isinstance(value, int):          # metadata version <= 8: rmw enum values
        if not 0 <= value < len(names):
            raise ValueError(f'bad {what} policy {value!r}')
        return names[value]
    if value not in names:
        raise ValueError(f'bad {what} policy {value!r}')
    return value


def _duration(value, what: str) -> tuple[int, int]:
    try:
        return int(value['sec']), int(value['nsec'])
    except (TypeError, KeyError, ValueError):
        raise ValueError(f'bad {what} duration {value!r}') from None


def parse_profiles(text_or_list) -> list[QosSpec]:
    """
    Return the profiles of the YAML text of a channel's metadata or an already-parsed list.

    ValueError (one line) for anything else; Refused for YAML nested deeper than MAX_DEPTH.
    """
    if isinstance(text_or_list, str):
        try:
            items = load_yaml(text_or_list, 'offered_qos_profiles', MAX_DEPTH)
        except yaml.YAMLError as exc:
            raise ValueError(f"offered_qos_profiles is not YAML: {' '.join(str(exc).split())}"
                             ) from None
    else:
        items = text_or_list
    if items is None:
        return []
    if not isinstance(items, list):
        raise ValueError(f'offered_qos_profiles is not a sequence: {items!r:.200}')
    profiles = []
    for item in items:
        if not isinstance(item, dict):
            raise ValueError(f'offered_qos_profiles item is not a map: {item!r:.200}')
        profiles.append(QosSpec(
            history=_policy(item.get('history', 'unknown'), HISTORY, 'history'),
            depth=int(item.get('depth', 0)),
            reliability=_policy(item.get('reliability', 'reliable'), RELIABILITY, 'reliability'),
            durability=_policy(item.get('durability', 'volatile'), DURABILITY, 'durability'),
            liveliness=_policy(item.get('liveliness', 'automatic'), LIVELINESS, 'liveliness'),
            avoid_ros_namespace_conventions=bool(
                item.get('avoid_ros_namespace_conventions', False)),
            **{name: _duration(item[name], name) if name in item else INFINITE
               for name in _DURATIONS}))
    return profiles
