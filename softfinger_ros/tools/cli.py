# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``softfinger``: bag tools for the swing sequence and the nodes' topics.

Subcommands: make-bag, info, process, plot, animate, fit, compare (no middleware), play, record
(rclpy). A BAG is an MCAP file or a ``ros2 bag record`` directory (metadata.yaml and its *.mcap
files). Errors print one line, ``softfinger: error: ...``, and exit with status 1 (2 for bad
usage, and for every bad input of fit and compare).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys


def _make_bag(args) -> int:
    from softfinger_ros.tools.make_bag import DEFAULT_START_NS, make_swing_bag
    start_ns = DEFAULT_START_NS if args.start_ns is None else args.start_ns
    count = make_swing_bag(args.out, rate_hz=args.rate, swings=args.swings,
                           start_ns=start_ns, compression=args.compression)
    print(f'wrote {count} JointState messages on /joint_states to {args.out}')
    return 0


def _info(args) -> int:
    from softfinger_ros.tools.info import bag_info
    info = bag_info(args.bag)
    print(info.format())
    if info.error:
        print(f'softfinger: error: {info.error}', file=sys.stderr)
        return 1
    return 0


def _process(args) -> int:
    from softfinger_ros.io.bag_reader import BagError
    from softfinger_ros.tools.process import process_bag
    try:
        summary = process_bag(args.input, args.output, topic=args.topic,
                              params_file=args.params_file, compression=args.compression)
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


def _plot(args) -> int:
    from softfinger_ros.tools.plot import plot_outputs
    for path in plot_outputs(args.bag, args.out, namespace=args.namespace):
        print(f'wrote {path}')
    return 0


def _animate(args) -> int:
    from softfinger_ros.tools.animate import animate_bag
    for path in animate_bag(args.bag, args.out, topic=args.topic, fps=args.fps, every=args.every):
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
    count = record_bag(args.bag, topics=args.topics, duration=args.duration,
                       compression=args.compression, max_messages=args.max_messages)
    print(f'recorded {count} messages to {args.bag}')
    return 0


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
    from softfinger_ros.tools.calibrate import run_fit
    return _calibration(lambda: run_fit(
        args.bag, args.fit, params_file=args.params_file, topic=args.topic,
        pose_topic=args.pose_topic, wrench_topics=args.wrench_topics, effort=args.effort,
        out_yaml=args.out, plot=args.plot, max_evaluations=args.max_evaluations))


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
    compression = {'choices': ('zstd', 'lz4', 'none'), 'default': 'zstd',
                   'help': 'chunk compression (default zstd)'}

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
    p.set_defaults(run=_process)

    p = sub.add_parser('plot', help='PNG figures from an outputs bag')
    p.add_argument('bag', type=Path)
    p.add_argument('--out', type=Path, default=Path('.'), help='output directory (default .)')
    p.add_argument('--namespace', default=None, metavar='NS',
                   help="the solver's namespace in the bag, e.g. /gripper (default: the one "
                        "namespace whose topics have the solver's names and types)")
    p.set_defaults(run=_plot)

    p = sub.add_parser('animate', help="swing.gif and grasp.png from a bag's grasp_markers, "
                                       'drawn top-down')
    p.add_argument('bag', type=Path)
    p.add_argument('--out', type=Path, default=Path('.'), help='output directory (default .)')
    p.add_argument('--topic', default=None, help='MarkerArray topic (default: the one whose '
                                                 'name ends in grasp_markers)')
    p.add_argument('--fps', type=float, default=30.0, help='GIF frame rate (default 30)')
    p.add_argument('--every', type=int, default=1, help='draw every N-th message (default 1)')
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
    p.add_argument('--topics', nargs='+', required=True)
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
        p.add_argument('bag', type=Path)
        if name == 'fit':
            p.add_argument('--fit', required=True, metavar='NAME[,NAME...]',
                           help='the parameters to fit, comma-separated (docs/calibration.md; '
                                'a name that is not fittable is answered with the list)')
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
        p.add_argument('--params-file', type=Path, default=None,
                       help="ROS 2 params file: the model to start from (stability_node's "
                            "values) and the measurement parameters; default: the nodes' "
                            'defaults')
        if name == 'fit':
            p.add_argument('--out', type=Path, default=None, metavar='PARAMS.yaml',
                           help='write the fitted parameters as a params file')
            p.add_argument('--max-evaluations', type=int, default=100, metavar='N',
                           help='give up after N re-trackings of the path (default 100)')
        p.add_argument('--plot', type=Path, default=None, metavar='DIR',
                       help='write measured_vs_predicted.png and residuals.png into DIR')
        p.set_defaults(run=_fit if name == 'fit' else _compare)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from softfinger_ros.io.bag_reader import BagError
    try:
        return args.run(args)
    except (BagError, ValueError, OSError) as exc:
        if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
            exc = f'{exc.filename}: {exc.strerror}'      # '<file>: <what>' like the others
        print(f'softfinger: error: {exc}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
