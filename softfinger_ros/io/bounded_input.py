# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Files a user names, read within bounds: what a path is, how much is read, how deep YAML nests.

Every check raises :class:`Refused` (a ValueError) with one line naming the path, before more
than the bound is read or anything is composed: a FIFO, device or socket where a file is expected
(opening a FIFO would block until someone writes to it), a file larger than its bound (read at
most the bound and one byte, so ``/dev/zero`` or a growing file cannot exhaust memory), YAML
nested deeper than its bound (checked on the event stream, which needs no recursion: composing
thousands of levels overflows the stack) or with aliases, and an output that is one of the inputs
(by device and inode, so a hard link or a symlink is caught too), or an output that exists and is
not a regular file (a device, FIFO or socket is never written to nor renamed over: renaming a
temporary file onto ``/dev/null`` replaces the machine's device node). The ``softfinger``
command exits with status 2 for a refusal (docs/errors.md). No rclpy.
"""
from __future__ import annotations

import os
from pathlib import Path
import stat
from typing import BinaryIO, Iterable

import yaml


class Refused(ValueError):
    """A path or a file's content refused by a bound or a check of its kind (exit status 2)."""


_KINDS = ((stat.S_ISFIFO, 'a FIFO'), (stat.S_ISCHR, 'a character device'),
          (stat.S_ISBLK, 'a block device'), (stat.S_ISSOCK, 'a socket'))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), 'not a regular file')


def open_regular(path: str | Path) -> BinaryIO:
    """
    Open ``path`` for reading in binary; Refused unless it is a regular file.

    Opened without blocking, so a FIFO is refused instead of waiting for a writer. OSError as
    ``open`` raises it (e.g. a missing file).
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            what = 'a directory' if stat.S_ISDIR(mode) else _kind(mode)
            raise Refused(f'{path}: not a regular file ({what})')
        os.set_blocking(fd, True)
        return os.fdopen(fd, 'rb')
    except BaseException:
        os.close(fd)
        raise


def check_file_or_directory(path: str | Path) -> None:
    """Refused unless ``path`` is a regular file or a directory (OSError if it cannot be read)."""
    mode = os.stat(path).st_mode
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise Refused(f'{path}: not a regular file or directory ({_kind(mode)})')


def check_output(path: str | Path) -> None:
    """
    Refused when ``path`` exists and is not a regular file (a symlink is followed).

    A missing path passes (it is created); a directory is refused too.
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISREG(mode):
        what = 'a directory' if stat.S_ISDIR(mode) else _kind(mode)
        raise Refused(f'{path}: not a regular file ({what}): refusing to write it')


def read_bounded(path: str | Path, limit: int, what: str = 'it') -> bytes:
    """
    Return the content of the regular file ``path``; Refused if it has more than ``limit``.

    ``what`` names the file in the message (e.g. 'a params file').
    """
    with open_regular(path) as file:
        data = file.read(limit + 1)
    if len(data) > limit:
        raise Refused(f'{path}: more than the {limit} bytes {what} may have')
    return data


def check_yaml_bounds(text: str, where: str, max_depth: int,
                      loader: type = yaml.SafeLoader, max_elements: int | None = None) -> None:
    """
    Raise Refused for YAML nested deeper than ``max_depth`` levels, ValueError for an alias.

    ``max_elements``: Refused for more scalars, maps and lists than that (the parse stops at the
    first one too many, so a huge list costs nothing more). The events are checked one by one,
    before anything is composed; yaml.YAMLError passes for the caller to word.
    """
    depth = elements = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            elements += 1
            if max_elements is not None and elements > max_elements:
                raise Refused(f'{where}: more than the {max_elements} elements (values, maps '
                              f'and lists) it may have, at line {event.start_mark.line + 1}')
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > max_depth:
                raise Refused(f'{where}: nested deeper than {max_depth} levels at line '
                              f'{event.start_mark.line + 1}')
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            raise ValueError(f'{where}: YAML aliases are not supported at line '
                             f'{event.start_mark.line + 1}')


def load_yaml(text: str, where: str, max_depth: int, loader: type = yaml.SafeLoader):
    """Return ``text`` composed by ``loader`` once :func:`check_yaml_bounds` passes."""
    check_yaml_bounds(text, where, max_depth, loader)
    return yaml.load(text, Loader=loader)   # noqa: S506 (a SafeLoader or a subclass of it)


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        info = path.stat()
    except OSError:
        return None
    return info.st_dev, info.st_ino


def check_not_an_input(output: str | Path, inputs: Iterable[str | Path],
                       what: str = 'the output') -> None:
    """
    Refused when ``output`` is one of ``inputs`` (the same file); a missing output passes.

    ``what`` names the output in the message (e.g. 'the partial output of a failed run').
    """
    target = _identity(Path(output))
    if target is None:
        return
    for source in inputs:
        if _identity(Path(source)) == target:
            same = '' if Path(source) == Path(output) else f' ({source}, the same file)'
            raise Refused(f'{output}: {what} would overwrite an input{same}: refusing')
