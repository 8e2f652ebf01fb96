# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger``: bag tools for the swing sequence and the nodes' topics.

Subcommands: make-bag, info, process, plot, animate, fit, compare (no middleware), play, record
(rclpy). A BAG is an MCAP file or a ``ros2 bag record`` directory (metadata.yaml and its *.mcap
files). Errors print one line, ``softfinger: error: ...`` (at most :data:`MESSAGE_LIMIT`
characters), and exit with status 1, or 2 for bad usage, for every bad input of fit and compare,
and for what a bound or a check refuses before reading or writing
(:class:`~softfinger_ros.io.bounded_input.Refused`: an output that is an input, a FIFO, a file
or chunk beyond its size, YAML nested too deep). SIGINT and SIGTERM are handled from the first
line of :func:`main`, before any heavy import: one line, ``softfinger: interrupted by SIGINT``,
and status 130 (143 for SIGTERM); ``process`` stops before its next input and keeps what it
wrote in ``OUT.partial.mcap``; a second signal changes nothing; ``play`` and ``record`` stop
cleanly (status 0) once they run.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import signal
import sys

from softfinger_ros import one_blas_thread


MESSAGE_LIMIT = 1000    # [characters] of an error line (a reason can quote a whole input)
EXIT_ERROR, EXIT_REFUSED = 1, 2
MIB = 1 << 20


class _Signals:
    """
    SIGINT and SIGTERM, from the first line of main: each is recorded in :attr:`received`.

    The first one raises KeyboardInterrupt (main prints one line and exits 128 + its number)
    unless :attr:`raise_first` is False (process checks :attr:`received` before every input
    instead); any later one is only recorded, so a second Ctrl-C cannot interrupt the clean-up.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self.raise_first = True
        self.previous = {sig: signal.signal(sig, self._handle)
                         for sig in (signal.SIGINT, signal.SIGTERM)}

    def _handle(self, signum, frame) -> None:
        self.received.append(signum)
        if len(self.received) == 1 and self.raise_first:
            raise KeyboardInterrupt

    def restore(self) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


_signals: _Signals | None = None


def _make_bag(args) -> int:
    from softfinger_ros.tools.make_bag import DEFAULT_START_NS, make_swing_bag
    start_ns = DEFAULT_START_NS if args.start_ns is None else args.start_ns
    count = make_swing_bag(args.out, rate_hz=args.rate, swings=args.swings,
                           start_ns=start_ns, compression=args.compression)
    print(f'wrote {count} JointState messages on /joint_states to {args.out}')
    return 0


def _info(args) -> int:
    from softfinger_ros.tools.info import bag_info
    from softfinger_ros.core.text_limits import truncate
    info = bag_info(args.bag, max_chunk_bytes=args.max_chunk_mib * MIB)
    print(info.format())
    if info.error:
        _error(truncate(info.error, MESSAGE_LIMIT))
        return EXIT_ERROR
    return 0


def _process(args) -> int:
    from softfinger_ros.io.bag_reader import BagError
    from softfinger_ros.tools.process import process_bag, ProcessInterrupted
    _signals.raise_first = False        # process stops before its next input instead
    try:
        summary = process_bag(args.input, args.output, topic=args.topic,
                              params_file=args.params_file, compression=args.compression,
                              max_chunk_bytes=args.max_chunk_mib * MIB,
                              parallel=args.jobs > 1, stop_requests=_signals.received)
    except ProcessInterrupted:
        raise
    except BagError as exc:     # OUT is not written; what precedes the damage may be kept
        if getattr(exc, 'summary', None) is not None:
            _print_summary(exc.summary, exc.partial)
        elif getattr(exc, 'partial', None) is not None:
            print(f'wrote {exc.partial} (the outputs before the error)')
        raise
    _print_summary(summary, args.output)
    return 0


def _print_summary(summary, output) -> None:
    print(f'read {summary.input_messages} JointState messages, solved {summary.solved}')
    for case, count in summary.cases.items():
        print(f'  {case}: {count}')
    print('wrote:')
    for topic, count in summary.written.items():
        print(f'  {topic}: {count}')
    if output is not None:
        print(f'wrote {output}')


def _check_outputs(bag: Path, out_dir: Path, names: tuple[str, ...]) -> None:
    """Refuse to write a figure over a file of ``bag``, or into what is not a regular file."""
    from softfinger_ros.io.bag_reader import bag_files
    from softfinger_ros.io.bounded_input import check_not_an_input, check_output
    inputs = bag_files(bag)
    for name in names:
        check_not_an_input(out_dir / name, inputs)
        check_output(out_dir / name)


def _plot(args) -> int:
    from softfinger_ros.tools.plot import plot_outputs
    _check_outputs(args.bag, args.out, ('fig10.png', 'timeseries.png'))
    for path in plot_outputs(args.bag, args.out, namespace=args.namespace,
                             max_chunk_bytes=args.max_chunk_mib * MIB):
        print(f'wrote {path}')
    return 0


def _animate(args) -> int:
    from softfinger_ros.tools.animate import animate_bag
    _check_outputs(args.bag, args.out, ('swing.gif', 'grasp.png'))
    for path in animate_bag(args.bag, args.out, topic=args.topic, fps=args.fps, every=args.every,
                            max_chunk_bytes=args.max_chunk_mib * MIB):
        print(f'wrote {path}')
    return 0


def _play(args) -> int:
    from softfinger_ros.nodes.bag_player import play_bag
    count = play_bag(args.bag, rate=args.rate, loop=args.loop, topics=args.topics,
                     clock=args.clock, wait_subscribers=args.wait_subscribers,
                     min_subscribers=args.min_subscribers, remap=args.remap,
                     settle=args.settle)
    print(f'published {count} messages')
    return 0


def _record(args) -> int:
    from softfinger_ros.nodes.bag_recorder import record_bag
    count = record_bag(args.bag, topics=args.topics or (), duration=args.duration,
                       compression=args.compression, max_messages=args.max_messages,
                       all_topics=args.all, regex=args.regex,
                       discovery_timeout=args.discovery_timeout)
    print(f'recorded {count} messages to {args.bag}')
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text!r}')
    return value


def _design(args) -> int:
    from softfinger_ros.tools.design import design_command
    return design_command(args)


def _design_plot(args) -> int:
    from softfinger_ros.tools.design_plot import heat_map, pareto_plot
    if args.pareto is not None:
        path, front = pareto_plot(args.dir, args.pareto[0], args.pareto[1], args.out)
        print(f'Pareto front of {args.pareto[0]} and {args.pareto[1]}: '
              f"{len(front)} designs ({', '.join(row['design'] for row in front)})")
    elif None in (args.x, args.y, args.metric):
        raise ValueError('give --x, --y and --metric for a heat map, or --pareto A B')
    else:
        path = heat_map(args.dir, args.x, args.y, args.metric, args.out)
    print(f'wrote {path}')
    return 0


def _fit(args) -> int:
    from softfinger_ros.tools.calibrate import fit_outputs, run_fit
    if args.out is not None:            # the fitted params files must not overwrite an input
        from softfinger_ros.io.bag_reader import bag_files
        from softfinger_ros.io.bounded_input import check_not_an_input
        inputs = [f for bag in args.bag for f in bag_files(bag)]
        inputs += args.params_file or []
        try:
            outputs = fit_outputs(args.bag, args.out)
        except ValueError:      # two bags of one stem: run_fit refuses them with the reason
            outputs = []
        for out in outputs:
            check_not_an_input(out, inputs)
    return _calibration(lambda: run_fit(
        args.bag, args.fit, per_recording=args.per_recording, params_file=args.params_file,
        topic=args.topic, pose_topic=args.pose_topic, wrench_topics=args.wrench_topics,
        effort=args.effort, out_yaml=args.out, plot=args.plot,
        max_evaluations=args.max_evaluations, exclude=args.exclude, workers=args.workers,
        scheduler=args.scheduler))


def _compare(args) -> int:
    from softfinger_ros.tools.calibrate import run_compare
    return _calibration(lambda: run_compare(
        args.bag, params_file=args.params_file, topic=args.topic, pose_topic=args.pose_topic,
        wrench_topics=args.wrench_topics, effort=args.effort, plot=args.plot))


def _calibration(run) -> int:
    """Run fit or compare: bad input is one line and exit status 2, and nothing is written."""
    from softfinger_ros.io.bag_reader import BagError
    try:
        return run()
    except (BagError, ValueError, OSError) as exc:
        if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
            exc = f'{exc.filename}: {exc.strerror}'
        print(f'softfinger: error: {exc}', file=sys.stderr)
        return 2


def _topic_pair(text: str) -> tuple[str, str]:
    right, sep, left = text.partition(',')
    if not sep or ',' in left or not (right or left):
        raise argparse.ArgumentTypeError(f'expected RIGHT,LEFT (one may be empty), got {text!r}')
    return right.strip(), left.strip()


def _remap_rule(text: str) -> tuple[str, str]:
    source, sep, target = text.partition(':=')
    if not sep or not source or not target or ':=' in target:
        raise argparse.ArgumentTypeError(f'expected FROM:=TO, got {text!r}')
    return source, target


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='softfinger', description="Bag tools for the swing sequence and the nodes' topics.")
    sub = parser.add_subparsers(dest='command', required=True)
    # io.bag_writer.Compression's values, not imported here: the CLI starts without numpy
    compression = {'choices': ('zstd', 'lz4', 'none'), 'default': 'zstd',
                   'help': 'chunk compression (default zstd)'}

    def max_chunk(p) -> None:
        p.add_argument('--max-chunk-mib', type=_positive_int, default=256, metavar='MIB',
                       help='refuse a chunk that declares more uncompressed MiB (default 256, '
                            'far above any real chunk: rosbag2 and these tools write 1 MiB)')

    p = sub.add_parser('make-bag', help="write the paper's swing sequence as /joint_states")
    p.add_argument('out', type=Path, nargs='?', default=Path('swing_sequence.mcap'))
    p.add_argument('--rate', type=float, default=100.0, help='sample rate [Hz] (default 100)')
    p.add_argument('--swings', type=int, default=3, help='number of swings (default 3)')
    p.add_argument('--start-ns', type=int, default=None,
                   help='stamp of the first sample [ns since epoch] (default fixed, 2025-12-06)')
    p.add_argument('--compression', **compression)
    p.set_defaults(run=_make_bag)

    p = sub.add_parser('info', help='topics, types, counts and duration of a bag')
    p.add_argument('bag', type=Path)
    max_chunk(p)
    p.set_defaults(run=_info)

    p = sub.add_parser('process', help='the nodes offline: solver and stability outputs of a '
                                       "bag's JointState")
    p.add_argument('input', type=Path)
    p.add_argument('output', type=Path)
    p.add_argument('--topic', default='/joint_states', help='input topic (default /joint_states)')
    p.add_argument('--params-file', type=Path, default=None,
                   help='ROS 2 params file of the nodes (e.g. config/softfinger.yaml); '
                        "default: the nodes' defaults")
    p.add_argument('--compression', **compression)
    max_chunk(p)
    p.add_argument('--jobs', type=int, choices=(1, 2), default=2,
                   help='processes: 2 (default) computes the diagnostics in a second one, '
                        '1 everything in one; the same output')
    p.set_defaults(run=_process)

    p = sub.add_parser('plot', help='PNG figures from an outputs bag')
    p.add_argument('bag', type=Path)
    p.add_argument('--out', type=Path, default=Path('.'), help='output directory (default .)')
    p.add_argument('--namespace', default=None, metavar='NS',
                   help="the solver's namespace in the bag, e.g. /gripper (default: the one "
                        "namespace whose topics have the solver's names and types)")
    max_chunk(p)
    p.set_defaults(run=_plot)

    p = sub.add_parser('animate', help="swing.gif and grasp.png from a bag's grasp_markers, "
                                       'drawn top-down')
    p.add_argument('bag', type=Path)
    p.add_argument('--out', type=Path, default=Path('.'), help='output directory (default .)')
    p.add_argument('--topic', default=None, help='MarkerArray topic (default: the one whose '
                                                 'name ends in grasp_markers)')
    p.add_argument('--fps', type=float, default=30.0, help='GIF frame rate (default 30)')
    p.add_argument('--every', type=int, default=1, help='draw every N-th message (default 1)')
    max_chunk(p)
    p.set_defaults(run=_animate)

    p = sub.add_parser('play', help="publish a bag's messages with their recorded timing")
    p.add_argument('bag', type=Path)
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='play again and again until Ctrl-C')
    p.add_argument('--topics', nargs='+', default=None, help='only these topics')
    p.add_argument('--clock', action='store_true', help='publish /clock from the log times')
    p.add_argument('--remap', action='append', default=[], type=_remap_rule, metavar='FROM:=TO',
                   help="publish the bag's topic FROM on TO (repeatable), e.g. "
                        '/gripper/joint_states:=/joint_states')
    p.add_argument('--wait-subscribers', type=float, default=2.0, metavar='SECONDS',
                   help='wait at most this long for every topic to have --min-subscribers '
                        'subscribers before the first message (default 2)')
    p.add_argument('--min-subscribers', type=int, default=1, metavar='N',
                   help='subscribers to wait for on every topic (default 1)')
    p.add_argument('--settle', type=float, default=None, metavar='SECONDS',
                   help="then wait this long for the subscribers' side of discovery, and as "
                        'long at the end (best-effort subscribers drop what comes earlier; '
                        'default 1)')
    p.set_defaults(run=_play)

    p = sub.add_parser('record', help='record topics into a bag until Ctrl-C')
    p.add_argument('bag', type=Path)
    selection = p.add_mutually_exclusive_group(required=True)     # what to record: one of
    selection.add_argument('--topics', nargs='+', default=None, help='these topics')
    selection.add_argument('-a', '--all', action='store_true',
                           help='every topic that is not hidden')
    selection.add_argument('-e', '--regex', default=None, metavar='REGEX',
                           help='every topic whose name matches REGEX (searched, as ros2 bag '
                                'record)')
    p.add_argument('--discovery-timeout', type=float, default=5.0, metavar='SECONDS',
                   help='before it says it records: wait at most this long for the named topics '
                        'to be discovered and matched (default 5; -a, -e: discovery runs 1 s)')
    p.add_argument('--duration', type=float, default=None, help='stop after this many seconds')
    p.add_argument('--max-messages', type=int, default=None, help='stop after this many messages')
    p.add_argument('--compression', **compression)
    p.set_defaults(run=_record)

    p = sub.add_parser('design', help='sweep fingertip, finger and object parameters over a '
                                      'task: one CSV row of metrics per design')
    p.add_argument('--vary', action='append', default=[], metavar='NAME=LO:HI:N',
                   help='a varied parameter (repeatable): N values from LO to HI, '
                        'log:LO:HI:N log-spaced; NAME=LO:HI with --sample')
    p.add_argument('--sample', type=int, default=None, metavar='N',
                   help='N designs of a Latin hypercube over the ranges instead of a grid')
    p.add_argument('--seed', type=int, default=0, help='seed of --sample (default 0)')
    p.add_argument('--task', default='swing', metavar='swing|grasp:FORCE|bag:PATH',
                   help="the paper's swing (default), a grasp at FORCE [N] turned across its "
                        'reachable orientations, or the joint path of a recorded bag')
    p.add_argument('--topic', default='/joint_states',
                   help='JointState topic of --task bag:PATH (default /joint_states)')
    p.add_argument('--metrics', default=None, metavar='A,B,...',
                   help='metrics to compute (default all; see docs/design.md)')
    p.add_argument('--params-file', type=Path, default=None,
                   help="ROS 2 params file for what is not varied (stability_node's section); "
                        "default: the nodes' defaults")
    p.add_argument('--workers', type=int, default=None, metavar='N',
                   help='local worker processes (default: the cores; 1 runs here)')
    p.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                   help='run on an existing Dask cluster instead')
    p.add_argument('--batch', type=int, default=None, metavar='N',
                   help='designs per Dask task (default: about 2 s of compute each)')
    p.add_argument('--out', type=Path, default=Path('design_sweep'),
                   help='output directory (default design_sweep)')
    p.add_argument('--resume', action='store_true',
                   help='continue the sweep in --out, skipping its finished designs')
    p.set_defaults(run=_design)

    p = sub.add_parser('design-plot', help="a heat map or a Pareto front of a design sweep's "
                                           'metrics')
    p.add_argument('dir', type=Path, help='the --out directory of softfinger design')
    p.add_argument('--x', default=None, help='varied parameter on the x axis')
    p.add_argument('--y', default=None, help='varied parameter on the y axis')
    p.add_argument('--metric', default=None, help='metric of the heat map')
    p.add_argument('--pareto', nargs=2, default=None, metavar=('A', 'B'),
                   help='the Pareto front of two metrics instead')
    p.add_argument('--out', type=Path, default=None, help='PNG path (default in DIR)')
    p.set_defaults(run=_design_plot)

    for name, help_text in (
            ('fit', "calibrate the model: fit parameters to a recording's measurements"),
            ('compare', "the model's predictions against a recording's measurements")):
        p = sub.add_parser(name, help=help_text)
        if name == 'fit':
            p.add_argument('bag', type=Path, nargs='+',
                           help='one or several recordings of the same gripper')
            p.add_argument('--fit', required=True, metavar='NAME[,NAME...]',
                           help='the parameters to fit, comma-separated (docs/calibration.md; '
                                'a name that is not fittable is answered with the list)')
            p.add_argument('--per-recording', default=None, metavar='NAME[,NAME...]',
                           help='of --fit, the parameters fitted once per bag (e.g. '
                                'object_width); the others are shared by all the bags')
        else:
            p.add_argument('bag', type=Path)
        p.add_argument('--topic', default='/joint_states',
                       help='the JointState topic (default /joint_states)')
        p.add_argument('--pose-topic', default=None, metavar='T',
                       help="the object's measured PoseStamped (default: pose_topic of "
                            '--params-file)')
        p.add_argument('--wrench-topics', type=_topic_pair, default=None, metavar='R,L',
                       help='the right and left fingertip WrenchStamped topics, one may be '
                            'empty (default: right/left_wrench_topic of --params-file)')
        p.add_argument('--effort', action='store_true',
                       help="compare the JointStates' finger efforts too (use_effort)")
        if name == 'fit':
            p.add_argument('--params-file', type=Path, action='append', default=None,
                           help="ROS 2 params file: the model to start from (stability_node's "
                                'values) and the measurement parameters; once for all the '
                                'bags, or once per bag in their order (each object its own '
                                "marker_offset); default: the nodes' defaults")
        else:
            p.add_argument('--params-file', type=Path, default=None,
                           help="ROS 2 params file: the model to start from (stability_node's "
                                "values) and the measurement parameters; default: the nodes' "
                                'defaults')
        if name == 'fit':
            p.add_argument('--out', type=Path, default=None, metavar='PARAMS.yaml|DIR',
                           help='write the fitted parameters as a params file; with several '
                                'bags a directory of <bag stem>.yaml')
            p.add_argument('--workers', type=int, default=1, metavar='N',
                           help="re-track the recordings' paths on N local processes "
                                '(default 1: here)')
            p.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                           help='re-track them on an existing Dask cluster instead')
            p.add_argument('--max-evaluations', type=int, default=100, metavar='N',
                           help='give up after N re-trackings of the path (default 100)')
            p.add_argument('--exclude', default='auto', metavar='auto|none|T0:T1[,T0:T1]',
                           help='intervals whose residuals stay far above the noise: left out '
                                'and fitted again (auto, the default), refused (none), or '
                                'the given ones left out (seconds from the first JointState; '
                                'one bag only)')
        p.add_argument('--plot', type=Path, default=None, metavar='DIR',
                       help='write measured_vs_predicted.png and residuals.png into DIR (with '
                            'several bags into DIR/<bag stem>)')
        p.set_defaults(run=_fit if name == 'fit' else _compare)
    return parser


def main(argv: list[str] | None = None) -> int:
    """
    Run ``softfinger`` with ``argv`` (default: the command line); return the exit status.

    Signals are handled from here on (:class:`_Signals`); called with ``argv`` (from Python),
    the previous handlers are restored at the end, else (the console script) they are ignored
    while the interpreter shuts down, which would otherwise restore their default action (a
    second Ctrl-C would kill the process with another status).
    """
    global _signals
    signals = _signals = _Signals()
    one_blas_thread()
    try:
        return _run(argv, signals)
    finally:
        if argv is not None:
            signals.restore()
        else:       # ignored from here on: the interpreter's shutdown restores SIG_DFL otherwise
            _ignore_signals()


def _run(argv: list[str] | None, signals: _Signals) -> int:
    try:
        args = build_parser().parse_args(argv)
        from softfinger_ros.io.bag_reader import BagError
        from softfinger_ros.io.bounded_input import Refused
        from softfinger_ros.core.text_limits import truncate
        try:
            return args.run(args)
        except Refused as exc:
            _error(truncate(str(exc), MESSAGE_LIMIT))
            return EXIT_REFUSED
        except (BagError, ValueError, OSError) as exc:
            if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
                exc = f'{exc.filename}: {exc.strerror}'      # '<file>: <what>' like the others
            if signals.received:            # the error a stop request ended the command with
                return _interrupted(signals, truncate(_kept(exc), MESSAGE_LIMIT))
            _error(truncate(str(exc), MESSAGE_LIMIT))
            return EXIT_ERROR
    except KeyboardInterrupt:
        return _interrupted(signals, '')


def _kept(exc) -> str:
    partial = getattr(exc, 'partial', None)
    return f'{exc}; what was done is kept in {partial}' if partial else f'{exc}'


def _ignore_signals() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def _error(message: str) -> None:
    print(f'softfinger: error: {message}', file=sys.stderr, flush=True)


def _interrupted(signals: _Signals, what: str) -> int:
    """Print the one line of an interrupted command; return 128 + the first signal's number."""
    signum = signals.received[0] if signals.received else signal.SIGINT
    detail = f': {what}' if what else ''
    print(f'softfinger: interrupted by {signal.Signals(signum).name}{detail}', file=sys.stderr,
          flush=True)
    return 128 + signum


if __name__ == '__main__':
    sys.exit(main())
