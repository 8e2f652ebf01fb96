# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 params files read without the middleware, the way rcl reads them, for ``softfinger process``.

``node_values(path, node_fqn, specs)`` returns the values a node of that fully qualified name would
start with: its specs' defaults overridden by every section that matches it, in file order (rcl
merges the sections into one ordered list and rclpy applies the matching ones in that order).
What a node would refuse is refused here with a one-line ValueError, by the same code
(:func:`~.parameter_specs.check_values` and the config builders run on the result).

The YAML is bounded before it is interpreted (:mod:`softfinger_ros.io.bounded_input`): a regular
file (a FIFO would block, a device never end), at most :data:`MAX_BYTES` read, nesting at most
:data:`MAX_DEPTH` levels and at most :data:`MAX_ELEMENTS` values, maps and lists (checked on the
event stream, which needs no recursion and stops at the first one too many), and no aliases
(rcl refuses them too: "Will not support aliasing"), so no input can hang or exhaust the stack
or memory. Every message is one line of at most
:data:`~softfinger_ros.core.text_limits.REASON_LIMIT` characters of the reason after the file
name.
Structure as rcl parses it: a map of node names (nested maps join namespaces with ``/``) down to a
``ros__parameters`` map, whose nested maps are dotted parameter names (``a: {b: 1}`` is ``a.b``).
"""
from __future__ import annotations

from pathlib import Path
import re
from typing import Any

from softfinger_ros.core.text_limits import truncate
from softfinger_ros.io.bounded_input import check_yaml_bounds, read_bounded, Refused
import yaml


class _RclLoader(yaml.SafeLoader):
    """
    SafeLoader that reads a number as rcl does (strtod).

    ``1e15`` and ``1.0e15`` are doubles, where YAML 1.1 (PyYAML) wants an exponent sign and
    would read a string.
    """


_RclLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$'), list('-+0123456789.'))

MAX_BYTES = 1 << 20   # [bytes] the shipped file is 4 KiB
MAX_DEPTH = 16        # [levels of maps and lists] the shipped file needs 3
MAX_ELEMENTS = 10_000  # [scalars, maps and lists] the shipped file has about 200
PARAMETERS_KEY = 'ros__parameters'


def _bounded_events(text: str, where: str) -> None:
    """
    Raise Refused beyond MAX_DEPTH or MAX_ELEMENTS, ValueError for an alias or bad YAML.

    The events are checked before anything is composed.
    """
    try:
        check_yaml_bounds(text, where, MAX_DEPTH, _RclLoader, MAX_ELEMENTS)
    except Refused:
        raise
    except ValueError as exc:
        raise ValueError(f'{exc} (nor by rcl)') from None
    except yaml.YAMLError as exc:       # its message spans lines: keep the error one line
        raise ValueError(truncate(f'{where}: not a ROS 2 params file: '
                                  f"{' '.join(str(exc).split())}")) from None


def _flatten(params: dict, prefix: str, out: dict[str, Any], where: str) -> None:
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            _flatten(value, f'{name}.', out, where)
        else:
            out[name] = value


def _sections(body: Any, name: str, out: list[tuple[str, dict[str, Any]]], where: str) -> None:
    if not isinstance(body, dict):
        raise ValueError(truncate(f'{where}: section {name!r} must be a map with '
                                  f'{PARAMETERS_KEY}, got {type(body).__name__}'))
    for key, value in body.items():
        if key == PARAMETERS_KEY:
            if not isinstance(value, dict):
                raise ValueError(truncate(f'{where}: {name}: {PARAMETERS_KEY} must be a map of '
                                          f'parameters, got {type(value).__name__}'))
            params: dict[str, Any] = {}
            _flatten(value, '', params, where)
            out.append((name, params))
        else:                           # a nested namespace or node name
            _sections(value, f"{name.rstrip('/')}/{key}", out, where)


def read_params_file(path: str | Path) -> list[tuple[str, dict[str, Any]]]:
    """
    Return the (node name pattern, {parameter: value}) sections of a params file, in file order.

    ValueError (one line) for anything rcl would not parse or that exceeds the bounds.
    """
    path = Path(path)
    where = str(path)
    text = read_bounded(path, MAX_BYTES, 'a params file').decode(errors='replace')
    _bounded_events(text, where)
    try:
        content = yaml.load(text, Loader=_RclLoader)   # noqa: S506 (a SafeLoader)
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: e.g. an integer of 5000 digits
        raise ValueError(truncate(f'{where}: not a ROS 2 params file: '
                                  f"{' '.join(str(exc).split())}")) from None
    if content is None:
        return []
    if not isinstance(content, dict):
        raise ValueError(f'{where}: not a ROS 2 params file (no map of node sections)')
    out: list[tuple[str, dict[str, Any]]] = []
    for name, body in content.items():
        _sections(body, str(name), out, where)
    return out


def section_matches(section: str, node_fqn: str) -> bool:
    """
    Return whether a params-file section applies to the node ``node_fqn`` (e.g. ``/solver_node``).

    Sections match as rcl matches them: a name without a leading slash is in the root namespace,
    ``/**`` stands for any number of namespace tokens, ``*`` for one token.
    """
    pattern = section if section.startswith('/') else '/' + section
    regex = re.escape(pattern).replace(r'/\*\*', '(/[^/]+)*').replace(r'\*', '[^/]+')
    return re.fullmatch(regex, node_fqn) is not None


def node_values(sections, node_fqn: str, specs) -> dict[str, Any]:
    """
    Return the specs' defaults overridden by the matching ``sections`` (later ones win).

    The values are not checked here (see :func:`~.parameter_specs.check_values`).
    """
    values = {spec.name: spec.default for spec in specs}
    for section, params in sections:
        if section_matches(section, node_fqn):
            values.update({k: v for k, v in params.items() if k in values})
    return values
