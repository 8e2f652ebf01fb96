# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Offline processing: what solver_node and stability_node publish, computed from a bag.

Streams the input (one chunk in memory) and feeds each JointState, in file order, to
:class:`~softfinger_ros.logic.solver_pipeline.SolverPipeline`, the one solver_node runs (same
mapping, input checks, counters, restarts and statuses, outputs encoded to CDR by the same
:mod:`~softfinger_ros.logic.hot_path` encoders). Runs of inputs of one shape that are valid
grasps or open fingers are solved in one loop and encoded and written as arrays (:class:`_Run`):
the same encoders and bytes as one message at a time, faster (docs/benchmarks.md).
Every output is stamped with its input's header stamp and logged at its input's log time:

- ``/object_pose`` (geometry_msgs/PoseStamped), ``/fingertip_displacements``
  (sensor_msgs/JointState), ``/potential_energy`` (std_msgs/Float64): per input, as the node;
- ``/predicted_effort`` (sensor_msgs/JointState): per input with a valid grasp, as the node;
- ``/solver_status`` (diagnostic_msgs/DiagnosticArray): every ``status_period`` of bag time, and
  when the input case changes or tracking restarts, at most every 50 ms (a change within that
  interval is reported 50 ms after the previous report), as the node does in wall time;
- ``/diagnostics``: the stability node's statuses (``energy well``, ``solver``, ``contact
  stiffness``, ``slip/roll``, ``manipulability``, ``generable wrench``, ``model residual``
  against the bag's measurement topics named by the stability node's parameters) of the latest
  state every 1/``diagnostics_rate`` of bag time, stamped with that input's stamp, by the node's
  own StatusReporter on a bag-time clock. Offline the state is the solver's own (no stamp join
  needed) and the wall-clock measurements (evaluation and index computation times) are left out,
  so the output is deterministic: same input, same bytes;
- ``/grasp_markers`` (visualization_msgs/MarkerArray): the node's marker timer in bag time --
  every 1/``marker_rate`` of bag time the latest solved state, if it changed, drawn by
  :func:`~softfinger_ros.logic.message_conversion.grasp_marker_bytes` and stamped with its
  input's stamp (none when ``marker_rate`` is 0).

No middleware: no rclpy import.
"""
from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Any

import numpy as np

from softfinger_ros import contract
from softfinger_ros.io import cdr, msg_schemas
from softfinger_ros.io.bag_reader import (bag_files, BagError, BagReader, BagTruncated, Channel,
                                          MAX_CHUNK_BYTES)
from softfinger_ros.io.bag_writer import BagWriter
from softfinger_ros.io.bounded_input import check_not_an_input, check_output
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.measurements import predicted_observables, SIDES
from softfinger_ros.logic.message_conversion import drawing, grasp_marker_bytes
from softfinger_ros.logic.node_configs import SolverConfig, StabilityConfig
from softfinger_ros.logic.params_file import node_values, read_params_file
from softfinger_ros.logic.residual_status import RESIDUAL_STATUS_NAME, ResidualMonitor
from softfinger_ros.logic.solver_pipeline import InputCase, model_signature, SolverPipeline
from softfinger_ros.logic.solver_statuses import (energy_well_check, ENERGY_WELL_STATUS_NAME,
                                                  solver_status_message,
                                                  SOLVER_STATUS_NAME, SolverStatusCheck,
                                                  STATUS_MIN_INTERVAL)
from softfinger_ros.logic.stability_statuses import INDEX_TIME_KEY, stability_family_checks
from softfinger_ros.logic.status_reporting import EvaluationContext, StatusCheck, StatusReporter
from softfinger_ros.tools.output_worker import OrderedOutputs


INPUT_TOPIC = '/' + contract.JOINT_STATES
POSE_TOPIC = '/' + contract.OBJECT_POSE
DISPLACEMENTS_TOPIC = '/' + contract.FINGERTIP_DISPLACEMENTS
ENERGY_TOPIC = '/' + contract.POTENTIAL_ENERGY
EFFORT_TOPIC = '/' + contract.PREDICTED_EFFORT
SOLVER_STATUS_TOPIC = '/' + contract.SOLVER_STATUS
GRASP_STATE_TOPIC = '/' + contract.GRASP_STATE
MARKER_TOPIC = '/' + contract.GRASP_MARKERS     # when marker_rate > 0
WALL_CLOCK_KEYS = {'evaluation time [ms]', INDEX_TIME_KEY}   # measured, so not reproducible
STATUS_MIN_INTERVAL_NS = round(STATUS_MIN_INTERVAL * 1e9)
ROW_TOPICS = (POSE_TOPIC, DISPLACEMENTS_TOPIC, ENERGY_TOPIC, EFFORT_TOPIC, GRASP_STATE_TOPIC)
OUTPUT_TOPICS = {POSE_TOPIC: msg_schemas.POSE_STAMPED,
                 DISPLACEMENTS_TOPIC: msg_schemas.JOINT_STATE,
                 ENERGY_TOPIC: msg_schemas.FLOAT64,
                 EFFORT_TOPIC: msg_schemas.JOINT_STATE,
                 SOLVER_STATUS_TOPIC: msg_schemas.DIAGNOSTIC_ARRAY,
                 contract.DIAGNOSTICS: msg_schemas.DIAGNOSTIC_ARRAY,
                 GRASP_STATE_TOPIC: msg_schemas.GRASP_STATE}
# what the live nodes offer, as a recorder sees it; the other topics are reliable and volatile
OFFERED_QOS = {SOLVER_STATUS_TOPIC: contract.SOLVER_STATUS_QOS.as_discovered()}


@dataclass
class ProcessSummary:
    """What one run read and wrote; ``cases`` counts inputs per :class:`InputCase` value."""

    input_messages: int = 0
    cases: dict[str, int] = field(default_factory=dict)
    written: dict[str, int] = field(default_factory=dict)
    truncated: str = ''

    @property
    def solved(self) -> int:
        return sum(n for case, n in self.cases.items() if InputCase(case).solved)


def load_parameters(params_file: str | Path | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """
    Return the (solver_node, stability_node) parameter values.

    The defaults, overridden by a ROS 2 params file's sections that match ``/solver_node`` and
    ``/stability_node`` as rcl matches them (:mod:`~softfinger_ros.logic.params_file`: bounded
    YAML, one-line ValueError). The values are checked by the nodes' own code when they are used
    (``SolverConfig.from_values``, ``StabilityConfig.from_values``).
    """
    sections = [] if params_file is None else read_params_file(params_file)
    return (node_values(sections, f'/{contract.SOLVER_NODE}', parameter_specs.SOLVER_PARAMETERS),
            node_values(sections, f'/{contract.STABILITY_NODE}',
                        parameter_specs.STABILITY_PARAMETERS))


def _field_lines(definition: str) -> list[str]:
    """Return the top-level type's field and constant lines, comments and blanks removed."""
    top = definition.split('\n' + msg_schemas.SEPARATOR + '\n', 1)[0]
    lines = (line.split('#', 1)[0].strip() for line in top.splitlines())
    return [' '.join(line.split()) for line in lines if line]


def check_joint_state_channel(path: Path, channel: Channel) -> None:
    """
    Check that ``channel`` carries CDR sensor_msgs/msg/JointState as Jazzy defines it.

    BagError with the reason otherwise.
    """
    if channel.type_name != msg_schemas.JOINT_STATE:
        raise BagError(f"{path}: unknown schema {channel.type_name or '(none)'!r} on "
                       f'{channel.topic} (expected {msg_schemas.JOINT_STATE})')
    if channel.message_encoding != 'cdr':
        raise BagError(f'{path}: {channel.topic} is encoded as {channel.message_encoding!r}, '
                       f'not cdr')
    schema = channel.schema
    if schema.encoding == 'ros2msg' and schema.data:
        theirs = _field_lines(schema.data.decode(errors='replace'))
        if theirs != _field_lines(msg_schemas.definition(msg_schemas.JOINT_STATE)):
            raise BagError(f"{path}: unknown schema: {channel.topic}'s {schema.name} definition "
                           f"differs from ROS 2 Jazzy's (fields {theirs})")


class _Stability:
    """
    The evaluation of stability_node, in bag time.

    Its tasks (energy well, solver and the four stability families) run by its StatusReporter on
    a clock that reads the bag's log time (so rate limits such as the generable wrench's, report
    ages and STALE follow the bag), with the wall-clock measurements (:data:`WALL_CLOCK_KEYS`)
    left out.
    """

    def __init__(self, values: dict[str, Any]):
        config = StabilityConfig.from_values(values)    # as stability_node does
        self.gripper, self.mapping = config.model
        self.period_ns = round(1e9 / float(values['diagnostics_rate']))
        self.stale_ns = round(config.stale_timeout * 1e9)
        self.thresholds = config.energy_well
        self.now_ns = 0
        self.updater = StatusReporter(contract.STABILITY_NODE, values['hardware_id'],
                                      clock=lambda: self.now_ns / 1e9)
        self.updater.add(StatusCheck(ENERGY_WELL_STATUS_NAME, energy_well_check))
        self.updater.add(StatusCheck(
            SOLVER_STATUS_NAME, SolverStatusCheck(model_signature(self.gripper, self.mapping)),
            needs_state=False))
        for task in stability_family_checks(config.family):
            self.updater.add(task)
        self.residuals = ResidualMonitor(config.measurements, config.residual_thresholds,
                                         clock=lambda: self.now_ns)
        self.updater.add(StatusCheck(RESIDUAL_STATUS_NAME, self.residuals.check,
                                     needs_state=False))

    def measure(self, path: Path, raw) -> None:
        """Give a measurement message of the bag to the model residual status."""
        self.now_ns = raw.log_time
        source, finger = self.residuals.config.topics[raw.channel.topic]
        expected = msg_schemas.POSE_STAMPED if source == 'pose' else msg_schemas.WRENCH_STAMPED
        if raw.channel.type_name != expected:
            raise BagError(f"{path}: {raw.channel.topic} is {raw.channel.type_name or 'untyped'}, "
                           f'not {expected}')
        try:
            if source == 'pose':
                self.residuals.add_pose(cdr.decode_pose_stamped(raw.data))
            else:
                self.residuals.add_wrench(cdr.decode_wrench_stamped(raw.data), finger)
        except cdr.CdrError as exc:
            self.residuals.reject('pose' if source == 'pose' else f'{SIDES[finger]} wrench',
                                  str(exc))

    def solved(self, log_time: int, msg, result) -> None:
        """Give a solved JointState and its prediction to the model residual status."""
        if not self.residuals.configured:
            return
        self.now_ns = log_time
        self.residuals.add_joint_state(msg, self.mapping)
        if result.state is not None:
            self.residuals.add_prediction(
                result.stamp_ns, predicted_observables(self.gripper, self.mapping, result.state))

    def statuses(self, now_ns: int, state, stamp_ns, solver_values: dict[str, str],
                 silence_ns: int) -> list:
        self.now_ns = now_ns
        ctx = EvaluationContext(gripper=self.gripper, state=state, stamp_ns=stamp_ns,
                                solver=solver_values, stale=silence_ns > self.stale_ns,
                                silence=silence_ns / 1e9, thresholds=self.thresholds)
        statuses = self.updater.evaluate(ctx)
        for status in statuses:
            status.values = [kv for kv in status.values if kv.key not in WALL_CLOCK_KEYS]
        return statuses


class _TimerOutputs:
    """
    What process writes on its timers, as CDR: the stability statuses and the grasp markers.

    Called in order, in this process or in :class:`~.output_worker.OrderedOutputs`'s worker.
    """

    def __init__(self, stability: _Stability, gripper, frame_id: str, marker_style):
        self.stability = stability
        self.gripper, self.frame_id, self.marker_style = gripper, frame_id, marker_style

    def diagnostics(self, now_ns: int, state, stamp_ns, solver_values: dict[str, str],
                    silence_ns: int) -> bytes:
        statuses = self.stability.statuses(now_ns, state, stamp_ns, solver_values, silence_ns)
        stamp = cdr.Time(*divmod(stamp_ns if stamp_ns is not None else now_ns, 1_000_000_000))
        return cdr.encode_diagnostic_array(cdr.DiagnosticArray(cdr.Header(stamp, ''), statuses))

    def markers(self, state, stamp_ns) -> bytes:
        return grasp_marker_bytes(self.gripper, state, stamp_ns, self.frame_id,
                                  self.marker_style)


def _writer(temporary: Path, out_path: Path, compression: str) -> BagWriter:
    """Return the output's writer, on ``temporary``; an OSError names ``out_path``."""
    try:
        return BagWriter(temporary, compression=compression, file_name=out_path.name)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(out_path)) from None


def _next_tick(due: int | None, t: int, period: int) -> int:
    """
    Return when a periodic timer that fired at ``t`` is due next.

    A ``period`` after its previous due time (after ``t`` the first time), skipping the periods
    the bag's time has jumped.
    """
    if period <= 0:
        raise ValueError(f'a timer period must be > 0 ns, got {period}')
    due = (t if due is None else due) + period
    while due <= t:
        due += period
    return due


def partial_path(out_path: Path) -> Path:
    """
    Return where a failed ``process`` keeps what it wrote before the error.

    ``out.partial.mcap`` for ``out.mcap``.
    """
    return out_path.with_name(f'{out_path.stem}.partial{out_path.suffix}')


class ProcessInterrupted(BagError):
    """A signal stopped process; ``.summary`` says what was done, ``.partial`` where it is."""


def process_bag(in_path: str | Path, out_path: str | Path, *, topic: str = INPUT_TOPIC,
                params_file: str | Path | None = None, compression: str = 'zstd',
                max_chunk_bytes: int = MAX_CHUNK_BYTES, parallel: bool = True,
                stop_requests: list | None = None) -> ProcessSummary:
    """
    Process ``in_path`` (a file or a rosbag2 directory) into ``out_path``.

    The output is written to a temporary file next to ``out_path`` and renamed to it only on
    success, so a failed run never leaves a partial (or clobbers an earlier) ``out_path``.
    BagError on bad input; when the input fails part way (damaged, out of order, a malformed
    message), what was processed before the error is a complete bag at :func:`partial_path`,
    named in the error's ``.partial``. A truncated input raises :class:`BagTruncated` after
    processing everything readable, with the summary in ``.summary``. Refused
    (:class:`~softfinger_ros.io.bounded_input.Refused`) before anything is read: an output (or
    its partial path) that is an input file, a chunk beyond ``max_chunk_bytes``.

    A device, FIFO or socket as ``out_path`` (or as its partial path) is refused too, before
    anything is read: the rename into place applies to regular files only.

    ``parallel``: the stability statuses are computed by a second process
    (:mod:`.output_worker`; the same bytes), unless the model residual status is configured, as
    every input feeds it; the markers are drawn here. ``stop_requests``: a list a signal handler
    appends the signal number to; processing stops before the next input and raises
    :class:`ProcessInterrupted` with what was done, kept at :func:`partial_path`.
    """
    in_path, out_path = Path(in_path), Path(out_path)
    inputs = bag_files(in_path) + ([in_path / 'metadata.yaml'] if in_path.is_dir() else [])
    inputs += [Path(params_file)] if params_file is not None else []
    check_not_an_input(out_path, inputs)
    check_not_an_input(partial_path(out_path), inputs, 'the partial output of a failed run')
    check_output(out_path)              # renamed onto: a regular file or nothing
    check_output(partial_path(out_path))
    temporary = out_path.with_name(f'.{out_path.name}.{os.getpid()}.tmp')
    try:
        summary = _process(in_path, out_path, temporary, topic, params_file, compression,
                           max_chunk_bytes, parallel, stop_requests)
        os.replace(temporary, out_path)
        return summary
    except BagError as exc:
        if getattr(exc, 'partial', None) is not None:
            os.replace(temporary, exc.partial)
        raise
    finally:
        temporary.unlink(missing_ok=True)


BATCH_INPUTS = 1024     # input messages read before they are handled (:meth:`_Run.inputs`)
RUN_INPUTS = 256        # the inputs first tried as one run (a short run costs the window)
MAX_RUN_INPUTS = 1024   # a run that fills its window doubles the next one's, up to this


class _Run:
    """
    One run's pipeline, timers and output in bag time: the two nodes' work on its inputs.

    :meth:`handle_one` handles one JointState as solver_node does (then the stability node's
    timers); :meth:`inputs` handles many: between the inputs at which a timer or a status is
    due, a run of valid grasps (or of inputs without contact) of one shape is solved by
    :meth:`~softfinger_ros.logic.solver_pipeline.SolverPipeline.handle_run` and written as rows
    (``BagWriter.write_rows``), the same bytes in the same order, without a Python call per
    message (tested against :meth:`handle_one` alone).
    """

    def __init__(self, in_path: Path, pipeline: SolverPipeline, stability: _Stability,
                 timers: _TimerOutputs, outputs: OrderedOutputs, message_rows,
                 solver_config: SolverConfig, summary: ProcessSummary):
        self.in_path, self.pipeline = in_path, pipeline
        self.stability, self.timers = stability, timers
        self.outputs, self.message_rows, self.summary = outputs, message_rows, summary
        self.status_name = f'{contract.SOLVER_NODE}: {SOLVER_STATUS_NAME}'
        self.hardware_id = solver_config.hardware_id
        self.status_period_ns = round(float(solver_config.status_period) * 1e9)
        self.marker_period_ns = solver_config.marker_period_ns
        self.next_heartbeat = self.next_diagnostics = self.next_markers = None
        self.drawn = self.state = self.state_stamp = self.last_status = None
        self.status_pending = False
        self.last_input_ns = 0
        self.solver_values_seen: dict[str, str] = {}
        # the model residual needs every message decoded; RUN_INPUTS 0: one input at a time
        self.in_runs = RUN_INPUTS > 0 and not stability.residuals.configured
        self.window = RUN_INPUTS

    def publish_status(self, log_time: int) -> None:
        self.last_status, self.status_pending = log_time, False
        msg = solver_status_message(self.pipeline, self.status_name, self.hardware_id, log_time)
        self.solver_values_seen = {kv.key: kv.value for kv in msg.status[0].values}
        self.outputs.put(SOLVER_STATUS_TOPIC, cdr.encode_diagnostic_array(msg), log_time)

    def _flush_due(self, t: int) -> bool:
        """Return whether a status held back by the 50 ms limit is due at ``t``."""
        return self.status_pending and t >= self.last_status + STATUS_MIN_INTERVAL_NS

    def _flush_status(self, t: int) -> None:
        """Publish a status held back by the 50 ms limit once due (the node's flush timer)."""
        if self._flush_due(t):
            self.publish_status(self.last_status + STATUS_MIN_INTERVAL_NS)

    def handle_one(self, raw) -> None:
        """Handle one input message, logged at ``raw.log_time``."""
        t = raw.log_time
        self._flush_status(t)
        self.summary.input_messages += 1
        try:
            msg = cdr.decode_joint_state(raw.data)
        except cdr.CdrError as exc:
            raise BagError(f'{self.in_path}: message on {raw.channel.topic} at log time {t} ns: '
                           f'{exc}') from None
        result = self.pipeline.handle(msg)
        self._write_outputs(t, result)
        self.stability.solved(t, msg, result)
        self._timers(t, result.new_episode or result.restarted)

    def _write_outputs(self, t: int, result) -> None:
        put = self.outputs.put
        pose, disp, energy = result.outputs
        if pose is not None:
            put(POSE_TOPIC, pose, t)
        if disp is not None:
            put(DISPLACEMENTS_TOPIC, disp, t)
        if energy is not None:
            put(ENERGY_TOPIC, energy, t)
        if result.effort is not None:
            put(EFFORT_TOPIC, result.effort, t)
        if result.grasp is not None:
            self.state, self.state_stamp, self.last_input_ns = result.state, result.stamp_ns, t
            put(GRASP_STATE_TOPIC, result.grasp, t)

    def _timers(self, t: int, new_episode: bool) -> None:
        """
        After an input: the solver status, the stability statuses and the markers, if due.

        ``new_episode``: the input starts an episode of its case or restarts tracking.
        """
        if self.next_heartbeat is None or t >= self.next_heartbeat:
            self.publish_status(t)
            self.next_heartbeat = _next_tick(self.next_heartbeat, t, self.status_period_ns)
        elif new_episode:
            if t - self.last_status >= STATUS_MIN_INTERVAL_NS:
                self.publish_status(t)
            else:
                self.status_pending = True
        if self.next_diagnostics is None or t >= self.next_diagnostics:
            evaluation = (t, self.state, self.state_stamp, dict(self.solver_values_seen),
                          t - self.last_input_ns)
            if self.stability.residuals.configured:   # fed by every input here: computed here
                self.outputs.put(contract.DIAGNOSTICS, self.timers.diagnostics(*evaluation), t)
            else:
                self.outputs.put_call(contract.DIAGNOSTICS, t, 'diagnostics', *evaluation)
            self.next_diagnostics = _next_tick(self.next_diagnostics, t, self.stability.period_ns)
        if self.marker_period_ns and (self.next_markers is None or t >= self.next_markers):
            drawn = drawing(self.state)
            if drawn != self.drawn:         # as the node: only a state that looks different
                self.drawn = drawn
                self.outputs.put_call(MARKER_TOPIC, t, 'markers', self.state, self.state_stamp,
                                      here=True)
            self.next_markers = _next_tick(self.next_markers, t, self.marker_period_ns)

    def inputs(self, raws: list) -> None:
        """Handle consecutive input messages, as :meth:`handle_one` one after the other would."""
        datas = [raw.data for raw in raws]
        i = 0
        while i < len(raws):
            self.handle_one(raws[i])
            i += 1
            if self.in_runs and i < len(raws):
                window = datas[i:i + self.window]
                block = cdr.decode_joint_state_block(window)
                run = None if block is None else self.pipeline.handle_run(block)
                full = run is not None and len(run) == len(window)
                self.window = min(2 * self.window, MAX_RUN_INPUTS) if full else RUN_INPUTS
                if run is not None:
                    self._run(run, np.fromiter((raw.log_time for raw in raws[i:i + len(run)]),
                                               np.int64, len(run)))
                    i += len(run)

    def _next_due(self, times: list[int], start: int, episodes: list[int]) -> int:
        """Return the first input from ``start`` at which a timer or a status is due."""
        due = [len(times)]
        for deadline in (self.next_heartbeat, self.next_diagnostics,
                         self.next_markers if self.marker_period_ns else -1,
                         self.last_status + STATUS_MIN_INTERVAL_NS if self.status_pending else -1):
            if deadline is None:
                return start
            if deadline >= 0:
                due.append(bisect_left(times, deadline))    # the first t >= deadline
        due.append(episodes[bisect_left(episodes, start)])
        return max(start, min(due))

    def _run(self, run, times: np.ndarray) -> None:
        """Write a solved run (log times ``times``): rows between the inputs with timers due."""
        rows = {}       # of a valid grasp (True) or of no contact: every input's, for each case
        for contact in {bool(ok) for ok in np.unique(run.ok)}:
            rows[contact] = self.message_rows(ROW_TOPICS, self.pipeline.encode_run(run, contact),
                                              times)
        times = times.tolist()      # as lists: looked up once per timer, numpy's calls cost more
        episodes = [*np.flatnonzero(run.new_episode).tolist(), len(times)]
        cases = (run.ok.tolist(), (np.flatnonzero(run.ok[1:] != run.ok[:-1]) + 1).tolist())
        start = 0
        while start < len(times):
            due = self._next_due(times, start, episodes)
            if due == len(times):
                self._put_rows(run, rows, times, cases, start, due)
                break
            t = times[due]
            if self._flush_due(t):
                self._put_rows(run, rows, times, cases, start, due)
                run.commit(due)
                self._flush_status(t)
                start = due
            self._put_rows(run, rows, times, cases, start, due + 1)
            run.commit(due + 1)
            self._timers(t, bool(run.new_episode[due]))
            start = due + 1
        run.commit(len(times))

    def _put_rows(self, run, rows: dict, times: list[int], cases: tuple, start: int,
                  stop: int) -> None:
        """
        Write the outputs of inputs ``start`` to ``stop`` of a run as rows, case by case.

        ``cases``: whether each input of the run is a valid grasp, and where that changes.
        """
        if stop > start:
            ok, changes = cases
            cuts = [start, *changes[bisect_right(changes, start):bisect_left(changes, stop)],
                    stop]
            for first, end in zip(cuts, cuts[1:]):
                self.outputs.put_rows(rows[ok[first]], first, end)
            self.summary.input_messages += stop - start
            self.state, self.state_stamp = run.states[stop - 1], int(run.stamps_ns[stop - 1])
            self.last_input_ns = times[stop - 1]


def _process(in_path: Path, out_path: Path, temporary: Path, topic: str, params_file,
             compression: str, max_chunk_bytes: int, parallel: bool,
             stop_requests: list | None) -> ProcessSummary:
    solver_values, stability_values = load_parameters(params_file)
    try:
        solver_config = SolverConfig.from_values(solver_values)     # as solver_node does
        (gripper, mapping), marker_style = solver_config.model, solver_config.marker_style
        marker_period_ns = solver_config.marker_period_ns
        stability = _Stability(stability_values)
    except ValueError as exc:   # a value the nodes would refuse: say where it comes from
        raise ValueError(f"{params_file or 'default parameters'}: {exc}") from None
    pipeline = SolverPipeline(gripper, mapping, solver_values['frame_id'])
    summary = ProcessSummary()
    checked: set[int] = set()
    output_topics = dict(
        OUTPUT_TOPICS, **({MARKER_TOPIC: msg_schemas.MARKER_ARRAY} if marker_period_ns else {}))
    read_error = None
    stop_requests = [] if stop_requests is None else stop_requests
    timers = _TimerOutputs(stability, gripper, pipeline.frame_id, marker_style)
    with BagReader(in_path, max_chunk_bytes) as reader, \
            _writer(temporary, out_path, compression) as out, \
            OrderedOutputs(out.write, timers, parallel, out.write_rows) as outputs:
        for name, type_name in output_topics.items():
            out.add_topic(name, type_name, [OFFERED_QOS.get(name, contract.DEFAULT_OFFER)])
        run = _Run(in_path, pipeline, stability, timers, outputs, out.message_rows,
                   solver_config, summary)
        measured = set(stability.residuals.config.topics) - {topic}
        batch: list = []
        try:
            try:
                for raw in reader.messages({topic} | measured):
                    if stop_requests:
                        break
                    if raw.channel.topic in measured:
                        pending, batch = batch, []
                        run.inputs(pending)
                        stability.measure(in_path, raw)
                        continue
                    if raw.channel.id not in checked:
                        check_joint_state_channel(in_path, raw.channel)
                        checked.add(raw.channel.id)
                    batch.append(raw)
                    if len(batch) >= BATCH_INPUTS:
                        pending, batch = batch, []
                        run.inputs(pending)
            finally:        # what was read before an error or a stop is handled (and kept)
                run.inputs(batch)
        except BagTruncated as exc:
            summary.truncated = str(exc)
        except BagError as exc:         # the outputs so far are kept, as for a truncated bag
            read_error = exc
        if run.status_pending:
            run.publish_status(run.last_status + STATUS_MIN_INTERVAL_NS)
        outputs.finish()
        summary.cases = {case: n for case, n in pipeline.counters.items()
                         if case in {c.value for c in InputCase} and n}
        summary.written = {name: out.count(name) for name in output_topics}
    partial = partial_path(out_path) if summary.input_messages else None
    if read_error is not None:
        read_error.partial = partial
        raise read_error
    if stop_requests:
        count = summary.input_messages
        plural = '' if count == 1 else 's'
        error = ProcessInterrupted(f'{in_path}: stopped after {count} input message{plural}')
        error.summary, error.partial = summary, partial
        raise error
    if summary.truncated:
        error = BagTruncated(summary.truncated)
        error.summary, error.partial = summary, partial
        raise error
    if summary.input_messages == 0:
        topics = sorted({f'{c.topic} ({c.type_name})' for c in reader.channels.values()})
        raise BagError(f'{in_path}: no messages on {topic}; the bag has '
                       f"{', '.join(topics) or 'no topics'}")
    if summary.solved == 0:
        raise BagError(f'{in_path}: no finger joints: no message on {topic} names both '
                       f'{mapping.right_joint!r} and {mapping.left_joint!r} with finite positions')
    return summary
