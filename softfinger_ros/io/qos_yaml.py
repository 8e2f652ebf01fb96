"""QoS profiles as rosbag2 (Jazzy, metadata version 9) stores them: a YAML sequence of maps.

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

from dataclasses import dataclass, replace

import yaml

INFINITE = (9223372036, 854775807)   # RMW_DURATION_INFINITE as {sec, nsec}
UNSPECIFIED = (0, 0)

HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown",
              "best_available")
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile; the defaults are what a default rclpy publisher is seen to offer."""

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    def to_yaml_lines(self, indent: str = "") -> list[str]:
        """Block-style lines of one sequence item, ``indent`` before the ``- ``."""
        lines = [f"history: {self.history}", f"depth: {self.depth}",
                 f"reliability: {self.reliability}", f"durability: {self.durability}"]
        for name in ("deadline", "lifespan"):
            sec, nsec = getattr(self, name)
            lines += [f"{name}:", f"  sec: {sec}", f"  nsec: {nsec}"]
        sec, nsec = self.liveliness_lease_duration
        lines += [f"liveliness: {self.liveliness}", "liveliness_lease_duration:",
                  f"  sec: {sec}", f"  nsec: {nsec}",
                  f"avoid_ros_namespace_conventions: {str(self.avoid_ros_namespace_conventions).lower()}"]
        return [indent + ("- " if i == 0 else "  ") + line for i, line in enumerate(lines)]

    def as_discovered(self) -> "QosProfile":
        """What a recorder sees this publisher offer: discovery carries no history or depth."""
        return replace(self, history="unknown", depth=0)


DEFAULT_OFFER = QosProfile()
SOLVER_STATUS = QosProfile(history="keep_last", depth=1, reliability="reliable",
                           durability="transient_local")
"""solver_node's ``solver_status`` publisher (latched: a late subscriber reads the last status);
the node creates it from this, and ``process`` records ``SOLVER_STATUS.as_discovered()``."""


def dump_profiles(profiles: list[QosProfile], indent: str = "") -> str:
    """The ``offered_qos_profiles`` YAML text (no trailing newline, like ``YAML::Dump``)."""
    if not profiles:
        return "[]"
    return "\n".join(line for p in profiles for line in p.to_yaml_lines(indent))


def _policy(value, names: tuple[str, ...], what: str) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise ValueError(f"bad {what} policy {value!r}")
    if isinstance(value, int):          # metadata version <= 8: rmw enum values
        if not 0 <= value < len(names):
            raise ValueError(f"bad {what} policy {value!r}")
        return names[value]
    if value not in names:
        raise ValueError(f"bad {what} policy {value!r}")
    return value


def _duration(value, what: str) -> tuple[int, int]:
    try:
        return int(value["sec"]), int(value["nsec"])
    except (TypeError, KeyError, ValueError):
        raise ValueError(f"bad {what} duration {value!r}") from None


def parse_profiles(text_or_list) -> list[QosProfile]:
    """Profiles from the YAML text of a channel's metadata or an already-parsed list."""
    items = yaml.safe_load(text_or_list) if isinstance(text_or_list, str) else text_or_list
    if items is None:
        return []
    if not isinstance(items, list):
        raise ValueError(f"offered_qos_profiles is not a sequence: {items!r}")
    profiles = []
    for item in items:
        if not isinstance(item, dict):
            raise ValueError(f"offered_qos_profiles item is not a map: {item!r}")
        profiles.append(QosProfile(
            history=_policy(item.get("history", "unknown"), HISTORY, "history"),
            depth=int(item.get("depth", 0)),
            reliability=_policy(item.get("reliability", "reliable"), RELIABILITY, "reliability"),
            durability=_policy(item.get("durability", "volatile"), DURABILITY, "durability"),
            liveliness=_policy(item.get("liveliness", "automatic"), LIVELINESS, "liveliness"),
            avoid_ros_namespace_conventions=bool(item.get("avoid_ros_namespace_conventions", False)),
            **{name: _duration(item[name], name) if name in item else INFINITE
               for name in _DURATIONS}))
    return profiles
