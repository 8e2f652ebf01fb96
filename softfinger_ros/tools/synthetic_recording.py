# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Synthetic recordings of a gripper that is not the paper's, for the tests and docs/calibration.md.

A "true" gripper (:class:`~softfinger_ros.core.calibration.CalibrationParameters`) runs the
swing sequence (Sec. VI) and its sensors record it, as a lab would with ``softfinger record``:

- ``/joint_states``: the driver's positions ``offset + sign * theta`` and efforts
  ``scale * sign * tau`` (plus noise), stamped at the samples;
- ``/camera/object_pose`` (PoseStamped in ``gripper_base``): a marker fixed on the object, seen
  ``delay`` after its JointState (its stamp), while the object is grasped;
- ``/right_sensor/wrench``, ``/left_sensor/wrench`` (WrenchStamped): the normal force along each
  fingertip's axis on +z, as delayed.

Every channel gets Gaussian noise and a few outliers of ``outlier_size`` noise levels. Run
``python -m softfinger_ros.tools.synthetic_recording OUT.mcap [--object-width W]`` for
:data:`DEMO_TRUTH` (grasping an object of another width).
"""
from __future__ import annotations

import argparse
from dataclasses import fields
import math
from pathlib import Path

import numpy as np
from softfinger_ros import contract
from softfinger_ros.core.calibration import CalibrationParameters, JointPath, predict_path
from softfinger_ros.core.frames import driver_position
from softfinger_ros.core.paper_parameters import (DEFAULT_FINGER_SPACING, DEFAULT_OBJECT_WIDTH,
                                                  PAPER_FINGER_LENGTH, PAPER_FINGERTIP_RADIUS,
                                                  PAPER_YOUNG_MODULUS)
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.tools.make_bag import DEFAULT_START_NS
from softfinger_ros.tools.process import INPUT_TOPIC


POSE_TOPIC = '/camera/object_pose'
WRENCH_TOPICS = ('/right_sensor/wrench', '/left_sensor/wrench')
NOISE = {'orientation': math.radians(0.1), 'position': 2e-4, 'force': 0.1, 'effort': 0.01}
DEMO_TRUTH = CalibrationParameters(
    young_modulus=0.6 * PAPER_YOUNG_MODULUS, fingertip_radius=PAPER_FINGERTIP_RADIUS,
    finger_length=PAPER_FINGER_LENGTH + 0.0015, finger_spacing=DEFAULT_FINGER_SPACING + 0.0005,
    object_width=DEFAULT_OBJECT_WIDTH - 0.002, right_offset=math.radians(1.5),
    left_offset=math.radians(-1.5))
"""The worked example's gripper: E x 0.6, L + 1.5 mm, W_fi + 0.5 mm, W_obj - 2 mm, +-1.5 deg."""


def write_synthetic_recording(path: str | Path, truth: CalibrationParameters = DEMO_TRUTH, *,
                              swings: int = 3, rate_hz: float = 100.0, seed: int = 0,
                              noise: dict[str, float] | None = None, outliers: int = 5,
                              outlier_size: float = 30.0, delay: float = 0.002,
                              pose: bool = True, wrenches: bool = True, effort: bool = True,
                              marker_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
                              start_ns: int = DEFAULT_START_NS,
                              angles: tuple[np.ndarray, np.ndarray] | None = None,
                              slip: tuple[float, float] | None = None) -> dict[str, int]:
    """
    Write the recording to ``path``; return the message count per topic.

    ``angles``: the closing angles (theta_r, theta_l) [rad] of every sample, at ``rate_hz``,
    instead of the swing sequence. ``slip``: (t0, t1) [s] in which the object has slipped out
    while the fingers go on: no force or effort, the object 30 mm lower (the tracker sees it).
    """
    noise = dict(NOISE, **(noise or {}))
    rng = np.random.default_rng(seed)
    if angles is None:
        seq = swing_sequence(rate_hz=rate_hz, swings=swings)
        t, theta_r, theta_l = seq.t, seq.theta_r, seq.theta_l
    else:
        theta_r, theta_l = (np.asarray(a, dtype=float) for a in angles)
        t = np.arange(len(theta_r)) / rate_hz
    n = len(t)
    stamps = start_ns + np.round(t * 1e9).astype(np.int64)
    right = driver_position(truth.right_sign, theta_r, truth.right_offset)
    left = driver_position(truth.left_sign, theta_l, truth.left_offset)
    prediction = predict_path(truth, JointPath(stamps, right, left, np.zeros(n, dtype=bool)))
    grasped = np.nonzero(prediction.valid)[0]
    slipped = np.zeros(n, dtype=bool) if slip is None else (t >= slip[0]) & (t <= slip[1])

    def noisy(values: np.ndarray, kind: str) -> np.ndarray:
        out = values + rng.normal(0.0, noise[kind], values.shape)
        if outliers and len(out):
            picked = rng.choice(len(out), min(outliers, len(out)), replace=False)
            out[picked] += rng.choice([-1.0, 1.0], len(picked)) * outlier_size * noise[kind]
        return out

    records: list[tuple[int, str, bytes]] = []
    names = (contract.RIGHT_JOINT, contract.LEFT_JOINT)
    efforts = prediction.channels('effort')
    efforts[slipped] = 0.0
    efforts = np.column_stack([noisy(np.nan_to_num(efforts[:, c]), 'effort') for c in (0, 1)])
    for i in range(n):
        header = cdr.Header(cdr.Time(*divmod(int(stamps[i]), 1_000_000_000)), '')
        records.append((int(stamps[i]), INPUT_TOPIC, cdr.encode_joint_state(cdr.JointState(
            header, names, (float(right[i]), float(left[i])), (),
            (float(efforts[i, 0]), float(efforts[i, 1])) if effort else ()))))
    seen = stamps[grasped] + round(delay * 1e9)
    if pose:
        theta = noisy(prediction.channels('orientation')[grasped, 0], 'orientation')
        centre = prediction.channels('position')[grasped]
        x, y = noisy(centre[:, 0], 'position'), noisy(centre[:, 1], 'position')
        y = y - 0.03 * slipped[grasped]
        along, across, turn = marker_offset
        yaw = theta - turn
        marker_x = x - np.cos(yaw) * along + np.sin(yaw) * across
        marker_y = y - np.sin(yaw) * along - np.cos(yaw) * across
        for stamp, mx, my, w in zip(seen.tolist(), marker_x.tolist(), marker_y.tolist(),
                                    yaw.tolist()):
            header = cdr.Header(cdr.Time(*divmod(stamp, 1_000_000_000)), contract.FRAME_ID)
            q = cdr.Quaternion(0.0, 0.0, math.sin(0.5 * w), math.cos(0.5 * w))
            records.append((stamp, POSE_TOPIC, cdr.encode_pose_stamped(cdr.PoseStamped(
                header, cdr.Pose(cdr.Point(mx, my, 0.0), q)))))
    if wrenches:
        forces = np.where(slipped[grasped, None], 0.0, prediction.channels('force')[grasped])
        frames = ('right_sensor', 'left_sensor')
        for finger, (topic, frame) in enumerate(zip(WRENCH_TOPICS, frames)):
            for stamp, f in zip(seen.tolist(), noisy(forces[:, finger], 'force').tolist()):
                header = cdr.Header(cdr.Time(*divmod(stamp, 1_000_000_000)), frame)
                records.append((stamp, topic, cdr.encode_wrench_stamped(cdr.WrenchStamped(
                    header, cdr.Wrench(cdr.Vector3(0.0, 0.0, f), cdr.Vector3(0.0, 0.0, 0.0))))))
    records.sort(key=lambda r: r[0])
    types = {INPUT_TOPIC: msg_schemas.JOINT_STATE, POSE_TOPIC: msg_schemas.POSE_STAMPED,
             WRENCH_TOPICS[0]: msg_schemas.WRENCH_STAMPED,
             WRENCH_TOPICS[1]: msg_schemas.WRENCH_STAMPED}
    with BagWriter(path) as bag:
        for topic in dict.fromkeys(r[1] for r in records):
            bag.add_topic(topic, types[topic])
        for log_time, topic, data in records:
            bag.write(topic, data, log_time)
        return {topic: bag.count(topic) for topic in types if bag.has_topic(topic)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m softfinger_ros.tools.synthetic_recording',
        description="A synthetic recording of the worked example's gripper (docs/calibration.md)")
    parser.add_argument('out', type=Path)
    parser.add_argument('--swings', type=int, default=3, help='swings of the sequence (3)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the noise (0)')
    parser.add_argument('--object-width', type=float, default=DEMO_TRUTH.object_width,
                        metavar='W', help="the grasped object's width [m] (default "
                                          f'{DEMO_TRUTH.object_width:g})')
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    truth = DEMO_TRUTH.with_values({'object_width': args.object_width})
    counts = write_synthetic_recording(args.out, truth, swings=args.swings, seed=args.seed)
    text = ', '.join(f'{f.name}={getattr(truth, f.name):.6g}' for f in fields(truth))
    print(f"wrote {args.out}: {', '.join(f'{t} {c}' for t, c in counts.items())}")
    print(f'true gripper: {text}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
