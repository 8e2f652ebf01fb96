# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
``ros2 softfinger <verb>``: the ``softfinger`` verbs as a ros2cli command, as ``ros2 bag`` is.

Registered in the ``ros2cli.command`` entry-point group (setup.py); imported only by ros2cli,
where it is installed. Every argument after ``softfinger`` goes to :func:`.cli.main` unchanged,
so the verbs, their options, messages and exit statuses are those of the ``softfinger`` command.
"""
from __future__ import annotations

import argparse

from ros2cli.command import CommandExtension


class SoftfingerCommand(CommandExtension):
    """Bag tools and design sweeps of softfinger_ros (the softfinger command's verbs)."""

    def add_arguments(self, parser, cli_name, *, argv=None):
        parser.add_argument('verb_args', nargs=argparse.REMAINDER, metavar='VERB ...',
                            help='a softfinger verb and its arguments (make-bag, info, process, '
                                 'plot, animate, fit, compare, play, record, design, '
                                 'design-plot); `ros2 softfinger -- -h` lists them')

    def main(self, *, parser, args):
        from softfinger_ros.tools.cli import main
        verb_args = list(args.verb_args)
        if verb_args[:1] == ['--']:
            verb_args = verb_args[1:]
        return main(verb_args)
