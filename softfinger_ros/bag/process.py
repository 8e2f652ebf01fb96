"""Offline processing: the solver over a bag's JointState, writing the nodes' output topics.

Streams the input (one chunk in memory), solves each sample in file order with the quasi-static
solver, and writes to the output bag, each message stamped with its input's header stamp and
logged at its input's log time:

- ``/object_pose`` (geometry_msgs/PoseStamped, frame ``gripper_base``): only when the grasp is valid;
- ``/fingertip_displacements`` (sensor_msgs/JointState ``right_fingertip``/``left_fingertip``:
  position d_r, d_l [m], effort the normal forces [N]);
- ``/potential_energy`` (std_msgs/Float64) [J].

Deterministic (same input, same output bytes) and no middleware: no rclpy import.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..gripper import GraspStatus, QuasiStaticSolver, TwoFingerGripper
from ..params import paper_gripper
from . import cdr, schemas
from .reader import BagError, BagReader, BagTruncated, Channel
from .writer import BagWriter

INPUT_TOPIC = "/joint_states"
RIGHT_JOINT, LEFT_JOINT = "right_finger_joint", "left_finger_joint"
FRAME_ID = "gripper_base"
FINGERTIP_NAMES = ("right_fingertip", "left_fingertip")
OUTPUT_TOPICS = {"/object_pose": schemas.POSE_STAMPED,
                 "/fingertip_displacements": schemas.JOINT_STATE,
                 "/potential_energy": schemas.FLOAT64}


@dataclass
class ProcessSummary:
    """What one run read and wrote."""

    input_messages: int = 0
    solved: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    written: dict[str, int] = field(default_factory=dict)
    truncated: str = ""

    def skip(self, reason: str) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + 1


def _field_lines(definition: str) -> list[str]:
    """The top-level type's field and constant lines, comments and blanks removed."""
    top = definition.split("\n" + schemas.SEPARATOR + "\n", 1)[0]
    lines = (line.split("#", 1)[0].strip() for line in top.splitlines())
    return [" ".join(line.split()) for line in lines if line]


def check_joint_state_channel(path: Path, channel: Channel) -> None:
    """BagError unless ``channel`` carries CDR sensor_msgs/msg/JointState as Jazzy defines it."""
    if channel.type_name != schemas.JOINT_STATE:
        raise BagError(f"{path}: unknown schema {channel.type_name or '(none)'!r} on "
                       f"{channel.topic} (expected {schemas.JOINT_STATE})")
    if channel.message_encoding != "cdr":
        raise BagError(f"{path}: {channel.topic} is encoded as {channel.message_encoding!r}, "
                       f"not cdr")
    schema = channel.schema
    if schema.encoding == "ros2msg" and schema.data:
        theirs = _field_lines(schema.data.decode(errors="replace"))
        if theirs != _field_lines(schemas.definition(schemas.JOINT_STATE)):
            raise BagError(f"{path}: unknown schema: {channel.topic}'s {schema.name} definition "
                           f"differs from ROS 2 Jazzy's ({theirs[:3]}...)")


def process_bag(in_path: str | Path, out_path: str | Path, *, topic: str = INPUT_TOPIC,
                right_joint: str = RIGHT_JOINT, left_joint: str = LEFT_JOINT,
                gripper: TwoFingerGripper | None = None, compression: str = "zstd",
                progress: Callable[[int], None] | None = None) -> ProcessSummary:
    """Process ``in_path`` into ``out_path``; BagError on bad input (after writing what was read).

    A truncated input is processed up to the damage, the output closed properly, then
    :class:`BagTruncated` is raised with the summary in ``.summary``.
    """
    in_path = Path(in_path)
    solver = QuasiStaticSolver(gripper or paper_gripper())
    summary = ProcessSummary(written={t: 0 for t in OUTPUT_TOPICS})
    checked: set[int] = set()
    encode_pose, encode_joints, encode_f64 = (cdr.encode_pose_stamped, cdr.encode_joint_state,
                                             cdr.encode_float64)
    sin, cos = math.sin, math.cos
    with BagReader(in_path) as reader, BagWriter(out_path, compression=compression) as out:
        for name, type_name in OUTPUT_TOPICS.items():
            out.add_topic(name, type_name)
        write = out.write
        written = summary.written
        try:
            for msg in reader.messages({topic}):
                if msg.channel.id not in checked:
                    check_joint_state_channel(in_path, msg.channel)
                    checked.add(msg.channel.id)
                summary.input_messages += 1
                joints = cdr.decode_joint_state(msg.data)
                names = joints.name
                if right_joint not in names or left_joint not in names:
                    summary.skip("missing finger joint")
                    continue
                if len(joints.position) != len(names):
                    summary.skip("length mismatch")
                    continue
                theta_r = joints.position[names.index(right_joint)]
                theta_l = joints.position[names.index(left_joint)]
                if not (math.isfinite(theta_r) and math.isfinite(theta_l)):
                    summary.skip("non-finite angle")
                    continue
                state = solver.solve(theta_r, theta_l)
                summary.solved += 1
                sec, nanosec, t = joints.sec, joints.nanosec, msg.log_time
                if state.status is GraspStatus.OK:
                    half = 0.5 * state.theta_obj
                    write("/object_pose", encode_pose(sec, nanosec, FRAME_ID, (state.x, state.y, 0.0),
                                                      (0.0, 0.0, sin(half), cos(half))), t)
                    written["/object_pose"] += 1
                    forces = (state.force_r, state.force_l)
                    energy = state.energy
                elif state.status is GraspStatus.NO_CONTACT:
                    forces, energy = (0.0, 0.0), 0.0
                else:
                    summary.skip(state.status.value)
                    continue
                write("/fingertip_displacements",
                      encode_joints(sec, nanosec, FRAME_ID, FINGERTIP_NAMES,
                                    (state.d_r, state.d_l), (), forces), t)
                write("/potential_energy", encode_f64(energy), t)
                written["/fingertip_displacements"] += 1
                written["/potential_energy"] += 1
                if progress is not None and summary.input_messages % 10000 == 0:
                    progress(summary.input_messages)
        except BagTruncated as exc:
            summary.truncated = str(exc)
    if summary.truncated:
        error = BagTruncated(summary.truncated)
        error.summary = summary
        raise error
    if summary.input_messages == 0:
        topics = sorted({f"{c.topic} ({c.type_name})" for c in reader.channels.values()})
        raise BagError(f"{in_path}: no messages on {topic}; the bag has {', '.join(topics) or 'no topics'}")
    if summary.solved == 0:
        raise BagError(f"{in_path}: no finger joints: no message on {topic} names both "
                       f"{right_joint!r} and {left_joint!r}")
    return summary
