# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
A bag as a calibration recording: the joint path the node solves and the matched measurements.

Read for ``softfinger fit`` and ``softfinger compare`` (no middleware). The JointStates on the
input topic are taken as solver_node takes them (the joint mapping's checks, tracking restarted
where the stamp goes backwards); the measurements are those of the stability node's measurement
parameters (:mod:`softfinger_ros.logic.measurements`), each matched to the JointState nearest
its stamp within ``stamp_tolerance``. Every measurement is counted: received, rejected (the
reason), matched, unmatched. Bad input raises :class:`RecordingError` with one line.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np
from softfinger_ros.core.calibration import (CalibrationParameters, EFFORT_SCALES, JointPath,
                                             Measurements, parameters_from)
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import BagReader
from softfinger_ros.logic.measurements import (effort_sample, match_nearest, MeasurementConfig,
                                               MeasurementRejected, pose_sample, SIDES,
                                               wrench_sample)
from softfinger_ros.logic.node_configs import StabilityConfig
from softfinger_ros.logic.parameter_specs import ModelConfig
from softfinger_ros.logic.solver_pipeline import InputError, JointMapping
from softfinger_ros.tools.process import (check_joint_state_channel, INPUT_TOPIC,
                                          load_parameters)


# how each kind is shown: factor from SI and unit
SHOWN = {'orientation': (180.0 / math.pi, 'deg'), 'position': (1e3, 'mm'), 'force': (1.0, 'N')}


class RecordingError(ValueError):
    """A recording that cannot be fitted or compared; the message is one line."""


@dataclass
class SourceCounts:
    """What happened to one source's measurements."""

    received: int = 0
    rejected: int = 0
    matched: int = 0
    unmatched: int = 0
    last_rejection: str = ''

    def line(self, tolerance_ns: int) -> str:
        text = f'{self.received} measurements, {self.matched} matched'
        if self.unmatched:
            text += (f', {self.unmatched} unmatched (no JointState within '
                     f'{tolerance_ns / 1e6:g} ms)')
        if self.rejected:
            text += f', {self.rejected} rejected ({self.last_rejection})'
        return text


@dataclass
class Recording:
    """The joint path, the measurements matched to it, and where they come from."""

    bag: Path
    topic: str
    path: JointPath
    measurements: list[Measurements]
    counts: dict[str, SourceCounts]
    config: MeasurementConfig
    start: CalibrationParameters
    mapping: JointMapping
    values: dict[str, Any]
    skipped: int = 0
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        stamps = self.path.stamps_ns
        return float(stamps.max() - stamps.min()) / 1e9 if len(stamps) else 0.0


def shown(kind: str, recording: Recording, fitted=()) -> tuple[float, str]:
    """
    Return (factor, unit) a kind's values are printed in.

    Efforts in the driver's units: N m when both effort scales are 1 and none is ``fitted``.
    """
    if kind == 'effort':
        newton_metres = (recording.config.effort_scales == (1.0, 1.0)
                         and not set(fitted) & set(EFFORT_SCALES))
        return 1.0, 'N m' if newton_metres else 'effort units'
    return SHOWN[kind]


def recording_values(params_file, *, pose_topic: str | None = None,
                     wrench_topics: tuple[str, str] | None = None,
                     effort: bool = False) -> dict[str, Any]:
    """
    Return stability_node's parameter values of ``params_file``, with the command's overrides.

    ``--pose-topic``, ``--wrench-topics`` and ``--effort``; checked by the node's own checks
    (ValueError naming the file).
    """
    _, values = load_parameters(params_file)
    if pose_topic is not None:
        values['pose_topic'] = pose_topic
    if wrench_topics is not None:
        values['right_wrench_topic'], values['left_wrench_topic'] = wrench_topics
    if effort:
        values['use_effort'] = True
    try:
        StabilityConfig.from_values(values)
    except ValueError as exc:
        raise RecordingError(f"{params_file or 'default parameters'}: {exc}") from None
    return values


def _check_topics(bag: Path, reader: BagReader, config: MeasurementConfig, topic: str) -> None:
    channels = {c.topic: c for c in reader.all_channels()}
    present = ', '.join(sorted(channels)) or 'no topics'
    expected = {topic: msg_schemas.JOINT_STATE}
    for name, (source, _) in config.topics.items():
        expected[name] = msg_schemas.POSE_STAMPED if source == 'pose' else \
            msg_schemas.WRENCH_STAMPED
    for name, type_name in expected.items():
        if name not in channels:
            raise RecordingError(f'{bag}: no topic {name} (the bag has {present})')
        if channels[name].type_name != type_name:
            raise RecordingError(f'{bag}: {name} is {channels[name].type_name}, not {type_name}')


def read_recording(bag: str | Path, values: dict[str, Any], *, topic: str = INPUT_TOPIC
                   ) -> Recording:
    """Read ``bag`` with the parameter ``values`` (:func:`recording_values`) into a recording."""
    bag = Path(bag)
    config = MeasurementConfig.from_values(values)
    if not config.kinds:
        raise RecordingError('no measurement topics: give --pose-topic, --wrench-topics or '
                             '--effort (or pose_topic, right_wrench_topic, left_wrench_topic, '
                             'use_effort in --params-file)')
    _, mapping = ModelConfig.from_values(values)
    stamps, right, left, restart = [], [], [], []
    efforts: list[tuple[int, float, float]] = []    # (path index, right, left)
    taken: dict[str, list] = {'pose': [], 'right wrench': [], 'left wrench': []}
    sources = {'pose': config.pose_topic, 'right wrench': config.wrench_topics[0],
               'left wrench': config.wrench_topics[1],
               'effort': f'{topic} effort' if config.use_effort else ''}
    counts = {s: SourceCounts() for s, t in sources.items() if t}
    skipped = 0
    with BagReader(bag) as reader:
        _check_topics(bag, reader, config, topic)
        checked: set[int] = set()
        for raw in reader.messages({topic, *config.topics}):
            name = raw.channel.topic
            if name != topic:
                source, finger = config.topics[name]
                label = 'pose' if source == 'pose' else f'{SIDES[finger]} wrench'
                counts[label].received += 1
                try:
                    if source == 'pose':
                        taken[label].append(pose_sample(cdr.decode_pose_stamped(raw.data),
                                                        config))
                    else:
                        taken[label].append(wrench_sample(cdr.decode_wrench_stamped(raw.data),
                                                          finger, config))
                except (MeasurementRejected, cdr.CdrError) as exc:
                    counts[label].rejected += 1
                    counts[label].last_rejection = str(exc)
                continue
            if raw.channel.id not in checked:
                check_joint_state_channel(bag, raw.channel)
                checked.add(raw.channel.id)
            try:
                msg = cdr.decode_joint_state(raw.data)
                theta_r, theta_l = mapping.angles(msg)
            except (cdr.CdrError, InputError):
                skipped += 1
                continue
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            restart.append(bool(stamps) and stamp < stamps[-1])
            stamps.append(stamp)
            p_r, p_l = mapping.positions(theta_r, theta_l)
            right.append(p_r)
            left.append(p_l)
            if config.use_effort:
                counts['effort'].received += 1
                try:
                    _, (e_r, e_l) = effort_sample(msg, mapping)
                except MeasurementRejected as exc:
                    counts['effort'].rejected += 1
                    counts['effort'].last_rejection = str(exc)
                    continue
                efforts.append((len(stamps) - 1, e_r, e_l))
                counts['effort'].matched += 1
    if not stamps:
        raise RecordingError(f'{bag}: no usable JointState on {topic}: none names both '
                             f'{mapping.right_joint!r} and {mapping.left_joint!r} with finite '
                             f'positions in range')
    path = JointPath(np.array(stamps, dtype=np.int64), np.array(right), np.array(left),
                     np.array(restart))
    measurements = _matched(path, taken, efforts, counts, config)
    for label, count in counts.items():
        if not count.matched:
            why = (f'{count.rejected} rejected ({count.last_rejection})' if count.rejected
                   and not count.unmatched else
                   f'no JointState stamp within {config.stamp_tolerance_ns / 1e6:g} ms of any '
                   f'of its {count.received - count.rejected} stamps')
            raise RecordingError(f'{sources[label]}: no measurement matched: {why}')
    return Recording(bag, topic, path, measurements, counts, config,
                     parameters_from(values), mapping, values, skipped, sources)


def _matched(path: JointPath, taken, efforts, counts, config) -> list[Measurements]:
    """Return the measurements matched to the path, counting the unmatched ones."""
    out = []
    pose = taken['pose']
    if pose:
        index = match_nearest(path.stamps_ns, [s for s, _ in pose], config.stamp_tolerance_ns)
        values = np.array([v for _, v in pose])
        keep = index >= 0
        counts['pose'].matched, counts['pose'].unmatched = int(keep.sum()), int((~keep).sum())
        i = index[keep]
        out.append(Measurements('orientation', i, np.zeros(len(i), dtype=int), values[keep, 0]))
        out.append(Measurements('position', np.concatenate([i, i]),
                                np.repeat([0, 1], len(i)),
                                np.concatenate([values[keep, 1], values[keep, 2]])))
    for finger, side in enumerate(SIDES):
        samples = taken[f'{side} wrench']
        if samples:
            index = match_nearest(path.stamps_ns, [s for s, _ in samples],
                                  config.stamp_tolerance_ns)
            keep = index >= 0
            count = counts[f'{side} wrench']
            count.matched, count.unmatched = int(keep.sum()), int((~keep).sum())
            out.append(Measurements('force', index[keep], np.full(int(keep.sum()), finger),
                                    np.array([force for _, force in samples])[keep]))
    if efforts:
        e = np.array(efforts)
        i = e[:, 0].astype(int)
        out.append(Measurements('effort', np.concatenate([i, i]), np.repeat([0, 1], len(i)),
                                np.concatenate([e[:, 1], e[:, 2]])))
    return out
