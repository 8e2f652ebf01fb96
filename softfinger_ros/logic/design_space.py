# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The design space of ``softfinger design``: which parameters vary, over which values.

Every parameter that can be varied is one of stability_node's (``parameter_specs``), with the
same unit and range the node enforces, so a sweep never rates a design the nodes would refuse.
``--vary NAME=LO:HI:N`` is a grid of N values (``log:LO:HI:N`` log-spaced); with ``--sample N``
the ranges are ``NAME=LO:HI`` and N designs are a Latin hypercube (scipy.stats.qmc) from a seed.
Integer parameters take the nearest integer. Errors are one-line ValueErrors.
"""
from __future__ import annotations

from dataclasses import dataclass
import itertools
import math
from typing import Any, Mapping, Sequence

import numpy as np
from softfinger_ros.core.design_rating import Design
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.stability_statuses import FamilyConfig


DESIGN_PARAMETER_NAMES = (
    'young_modulus', 'fingertip_radius', 'finger_length', 'finger_spacing', 'object_width',
    'object_mass', 'tau_slip', 'roughness_shear_product', 'torsion_shape_constant',
    'tangential_segments', 'moment_segments', 'finger_stiffness_a', 'finger_stiffness_b',
    'finger_stiffness_alpha', 'tangential_stiffness_ratio')
_SPECS = {spec.name: spec for spec in parameter_specs.STABILITY_PARAMETERS}
DESIGN_PARAMETERS = {name: _SPECS[name] for name in DESIGN_PARAMETER_NAMES}
MAX_VALUES_PER_PARAMETER = 100_000
MAX_DESIGNS = 10_000_000


def parameter_unit(name: str) -> str:
    """Return the unit of a design parameter: its ROS parameter's."""
    return DESIGN_PARAMETERS[name].unit


@dataclass(frozen=True)
class VariedParameter:
    """One ``--vary``: ``name`` over [low, high], ``count`` grid values (None when sampled)."""

    name: str
    low: float
    high: float
    count: int | None
    log: bool

    @property
    def integer(self) -> bool:
        return isinstance(DESIGN_PARAMETERS[self.name].default, int)

    def value(self, fraction: float) -> float | int:
        """Return the value at ``fraction`` in [0, 1] of the range (log-spaced if ``log``)."""
        if self.log:
            value = math.exp(math.log(self.low) + fraction * (math.log(self.high)
                                                              - math.log(self.low)))
        else:
            value = self.low + fraction * (self.high - self.low)
        value = min(max(value, self.low), self.high)
        return int(round(value)) if self.integer else float(value)

    def grid(self) -> list[float | int]:
        """Return the ``count`` grid values, both ends included (duplicates of integers merged)."""
        spaced = (np.geomspace if self.log else np.linspace)(self.low, self.high, self.count)
        return list(dict.fromkeys(int(round(v)) if self.integer else float(v) for v in spaced))


def _number(text: str, what: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f'--vary {name}: {what} must be a number, got {text!r}') from None
    if not math.isfinite(value):
        raise ValueError(f'--vary {name}: {what} must be finite, got {text!r}')
    return value


def parse_vary(text: str, sampled: bool = False) -> VariedParameter:
    """
    Return the VariedParameter of ``NAME=LO:HI:N`` (``NAME=log:LO:HI:N``; without N if sampled).

    ValueError (one line) for an unknown name, a malformed range, LO > HI, N < 1, a log range
    that is not positive, or a value outside the parameter's range.
    """
    name, sep, spec = text.partition('=')
    name = name.strip()
    if not sep:
        raise ValueError(f'--vary expects NAME=LO:HI:N, got {text!r}')
    if name not in DESIGN_PARAMETERS:
        raise ValueError(f'--vary: unknown parameter {name!r} (known: '
                         f"{', '.join(DESIGN_PARAMETER_NAMES)})")
    parts = spec.split(':')
    log = bool(parts) and parts[0] == 'log'
    parts = parts[1:] if log else parts
    form = 'LO:HI' if sampled else 'LO:HI:N'
    if len(parts) != (2 if sampled else 3):
        extra = ' (with --sample the count is the sample size)' if sampled else ''
        raise ValueError(f'--vary {name}: expected {name}=[log:]{form}{extra}, got {spec!r}')
    low, high = _number(parts[0], 'LO', name), _number(parts[1], 'HI', name)
    count = None
    if not sampled:
        try:
            count = int(parts[2])
        except ValueError:
            raise ValueError(f'--vary {name}: N must be an integer, got {parts[2]!r}') from None
        if count < 1:
            raise ValueError(f'--vary {name}: N must be >= 1, got {count}')
        if count > MAX_VALUES_PER_PARAMETER:
            raise ValueError(f'--vary {name}: N must be <= {MAX_VALUES_PER_PARAMETER}, got '
                             f'{count}')
    if low > high:
        raise ValueError(f'--vary {name}: LO > HI ({low:g} > {high:g})')
    if log and low <= 0.0:
        raise ValueError(f'--vary {name}: a log range needs LO > 0, got {low:g}')
    spec_range, unit = DESIGN_PARAMETERS[name].range, parameter_unit(name)
    for value in (low, high):
        if not spec_range[0] <= value <= spec_range[1]:
            raise ValueError(f"--vary {name}: {value:g} {unit} is outside the parameter's range "
                             f'[{spec_range[0]:g}, {spec_range[1]:g}] {unit}')
    if count is not None and count > 1 and low == high:
        raise ValueError(f'--vary {name}: N = {count} values of an empty range (LO = HI)')
    return VariedParameter(name, low, high, count, log)


def check_varied(varied: Sequence[VariedParameter], sample: int | None) -> None:
    """Raise ValueError unless the parameters are distinct and the sweep's size is sensible."""
    names = [v.name for v in varied]
    if not names:
        raise ValueError('give at least one --vary NAME=LO:HI:N')
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f'--vary {twice[0]} given more than once')
    if sample is not None and not 1 <= sample <= MAX_DESIGNS:
        raise ValueError(f'--sample must be in 1..{MAX_DESIGNS}, got {sample}')
    if sample is None:
        size = math.prod(len(v.grid()) for v in varied)
        if size > MAX_DESIGNS:
            raise ValueError(f'the grid has {size} designs, more than {MAX_DESIGNS}')


def design_points(varied: Sequence[VariedParameter], sample: int | None = None,
                  seed: int = 0) -> list[dict[str, float | int]]:
    """
    Return every design's varied values, in a fixed order.

    A grid (the product of the grids, the last ``--vary`` fastest) or, with ``sample``, a Latin
    hypercube of that many designs drawn with ``seed``.
    """
    check_varied(varied, sample)
    if sample is None:
        return [dict(zip((v.name for v in varied), values))
                for values in itertools.product(*(v.grid() for v in varied))]
    from scipy.stats import qmc     # here: solver_node imports this module's specs only

    unit = qmc.LatinHypercube(d=len(varied), rng=np.random.default_rng(seed)).random(sample)
    return [{v.name: v.value(float(row[j])) for j, v in enumerate(varied)} for row in unit]


def build_design(base: Mapping[str, Any], point: Mapping[str, float | int]) -> Design:
    """
    Return the core Design of stability_node's parameter values ``base`` with ``point`` applied.

    ValueError with the node's reason if the values are refused (checked as the node checks them).
    """
    values = dict(base)
    values.update(point)
    parameter_specs.check_values(values, parameter_specs.STABILITY_PARAMETERS)
    gripper, _ = parameter_specs.ModelConfig.from_values(values)
    return Design(gripper, FamilyConfig.from_values(values).params)
