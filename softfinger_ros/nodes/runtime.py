# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The console-script runtime every node shares.

``--executor`` argument, rclpy start-up with one-line errors, SIGINT/SIGTERM as a stop
flag (exit 0; installed by :mod:`.console_scripts` before the node is imported), spinning with
the shutdown handling of ros2/examples (KeyboardInterrupt and ExternalShutdownException end it
quietly, ``rclpy.try_shutdown``), the start-up log line and the node label of status names. Only
rclpy's public API: rcl's errors are RuntimeErrors there.
"""
from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
import re
import sys
import tempfile

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from softfinger_ros.logic import node_help
from softfinger_ros.logic.params_file import read_params_file
from softfinger_ros.nodes.console_scripts import stop_request, StopRequest


def restart_timer(timer, period_ns: int) -> None:
    """Set ``timer``'s period [ns] in place; it counts from now (a canceled timer starts again)."""
    timer.timer_period_ns = period_ns
    timer.reset()


def node_label(node: Node) -> str:
    """
    Return the node's fully qualified name without the leading slash.

    It is the first part of its status names: ``solver_node`` in the root namespace,
    ``gripper/solver_node`` in ``/gripper``, so the statuses of several grippers differ.
    """
    return node.get_fully_qualified_name().lstrip('/')


def startup_line(model: str, subscriptions, publishers) -> str:
    """Return the one start-up log line: the model, the joint mapping and the resolved topics."""
    return (f"{model}; subscribes {', '.join(s.topic_name for s in subscriptions)}; "
            f"publishes {', '.join(p.topic_name for p in publishers)}")


def spin(node: Node, executor_name: str = 'events', stop: StopRequest | None = None) -> None:
    """
    Spin ``node`` with the chosen executor until ``stop`` is requested or the context shuts down.

    Then destroy the node and shut the context down. With ``use_sim_time`` the
    SingleThreadedExecutor is spun whatever was chosen: rclpy's EventsExecutor sleeps for its
    timers on the wall clock (the TimersManager it shares with rclcpp, ros2/rclcpp#2480), so on
    /clock they fire early or late, where rcl's wait set wakes on every /clock jump.
    """
    if executor_name == 'events' and node.get_parameter('use_sim_time').value:
        node.get_logger().info("use_sim_time: spinning the SingleThreadedExecutor (rclpy's "
                               'EventsExecutor times its timers on the wall clock)')
        executor_name = 'single'
    if executor_name == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=node.context)
    else:
        executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        # spin_once in a loop: EventsExecutor.spin() of rclpy 7.1 does not return when the
        # context shuts down, and the loop checks the stop flag every 0.1 s at most
        while node.context.ok() and not (stop is not None and stop.requested):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=node.context)


def _argument_parser(prog: str, description: str, epilog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        usage=f'{prog} [-h] [--executor {{events,single}}] [--ros-args ...]')
    parser.add_argument('--executor', choices=('events', 'single'), default='events',
                        help='events (default: rclpy.experimental.EventsExecutor, lossless at '
                             '1 kHz in bench/bench_nodes.py, see docs/benchmarks.md) or single '
                             '(SingleThreadedExecutor)')
    return parser


def arguments_from_argv(argv, prog: str = 'solver_node', description: str = '',
                        node_name: str = 'solver_node') -> argparse.Namespace:
    """
    Parse ``--executor events|single`` from the non-ROS arguments.

    ``-h`` prints the usage with ``node_name``'s topics and parameters and exits 0, an unknown
    argument prints the usage and exits 2.
    """
    try:
        with _rcl_stderr_held():
            args = rclpy.utilities.remove_ros_args(argv)[1:]
    except RuntimeError:     # rcl's error for bad ROS arguments: rclpy.init reports them below
        args = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    return _argument_parser(prog, description, node_help.epilog(node_name)).parse_args(args)


def params_files(argv) -> list[str]:
    """Return the ``--params-file`` arguments of the ROS-argument sections of ``argv``."""
    files, ros, args = [], False, list(argv)
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def check_params_files(argv, prog: str) -> None:
    """
    Read every ``--params-file`` of ``argv`` with the package's bounded reader, before rcl does.

    rcl parses them with the arguments, unbounded (100,000 nested brackets kept a node deaf to
    SIGINT for 20 s); here a file beyond the bounds, or that is not a params file, is one line
    and exit status 1 at once.
    """
    for path in params_files(argv):
        try:
            read_params_file(path)
        except ValueError as error:
            raise SystemExit(f'{prog}: error: {one_line(error)}') from None
        except OSError as error:
            raise SystemExit(f'{prog}: error: {path}: {error.strerror or error}') from None


def one_line(error: BaseException) -> str:
    """Return an exception as one line, without rcl's source locations (``, at /src/x.c:12``)."""
    text = re.sub(r',? at \S+\.(?:c|cpp):\d+', '', str(error))
    return ' '.join(text.split()) or type(error).__name__


# rcl's errors are rclpy's RCLError, not public API; its base class RuntimeError is
START_UP_ERRORS = (RuntimeError, ParameterException, NameValidationException, ValueError,
                   TypeError)


@contextlib.contextmanager
def _rcl_stderr_held():
    """
    Hold back what rcl writes to stderr (fd 2) inside the block.

    It is passed on if the block succeeds, dropped if it raises (e.g. a params file rcl cannot
    parse), so that only our one-line error is printed.
    """
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        sys.stderr.write(held.read().decode(errors='replace'))


def run_node(node_class, args=None) -> None:
    """
    Run a node's console-script body.

    Parse the arguments, init rclpy, build ``node_class()``, spin until SIGINT or SIGTERM,
    exit 0 (also for a signal during start-up, checked between its steps). A bad params file or
    parameter prints one line and exits 1; a params file is read by the package's bounded reader
    first (:func:`check_params_files`). The node's module is named after its default node
    name (``nodes/solver_node.py``), which picks its ``-h`` text.
    """
    stop = stop_request()
    argv = sys.argv if args is None else list(args)
    prog = Path(argv[0]).name if argv else node_class.__name__
    module = sys.modules[node_class.__module__]
    description = (module.__doc__ or '').strip().splitlines()[0]
    module_name = module.__spec__.name if module.__spec__ else Path(module.__file__).stem
    check_params_files(argv, prog)      # before rcl parses them (with the arguments)
    arguments = arguments_from_argv(argv, prog, description, module_name.rsplit('.', 1)[-1])
    if stop.requested:
        return
    try:
        with _rcl_stderr_held():
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        node = node_class()
    except START_UP_ERRORS as error:
        rclpy.try_shutdown()
        raise SystemExit(f'{prog}: error: {one_line(error)}') from None
    except (KeyboardInterrupt, ExternalShutdownException):
        rclpy.try_shutdown()
        return
    spin(node, arguments.executor, stop)
