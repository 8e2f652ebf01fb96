# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Messages written in the order they are put, some of them computed by a second process.

``softfinger process`` writes, beside the outputs of every input, the outputs of its timers (the
stability statuses at 1 Hz of bag time, the markers at 30 Hz): a few milliseconds each, a third
of its time in one process. :class:`OrderedOutputs` hands those calls to a worker process (a fork,
so it starts with everything the parent holds) and goes on with the next inputs; every message
is still written in the order it was put, so the output is byte for byte the one process's
(tested). Calls go over the pipe in batches of :data:`BATCH`, each answered in order in one
message (a wake-up of each process per batch, not per call); a call that raises there raises
here, when its turn to be written comes, after every message put before it. A call can be made
``here`` instead (the markers: 30 KB each, which cost more to pass through the pipe than to
draw, docs/benchmarks.md). Rows of messages (``put_rows``) keep their turn like single messages.
The worker ignores SIGINT and SIGTERM (the parent decides when to stop) and ends when the parent
closes the pipe or dies. It never collects the garbage it inherits: a cycle left in the parent
(an rclpy node dropped, not destroyed) would be freed in a process whose DDS threads were not
forked, which crashed it; so the parent's objects are frozen (``gc.freeze``) across the fork.
Without ``fork`` (or with ``parallel`` False) every call runs here, at once. No rclpy.
"""
from __future__ import annotations

from collections import deque
import gc
import multiprocessing
import signal
from typing import Any, Callable


BATCH = 8                   # calls sent to the worker in one message
MAX_OUTSTANDING = 4 * BATCH     # calls the worker may be behind before put_call waits for it
DRAIN_EVERY = 256           # puts between looks at what the worker has answered
MAX_HELD = 1 << 20          # bytes put behind the worker's calls beyond which put sends them


def fork_available() -> bool:
    return 'fork' in multiprocessing.get_all_start_methods()


_PENDING = object()


def _serve(connection, target: Any) -> None:
    """Answer each batch of ``(method, args)`` calls: ``(True, result)`` or ``(False, error)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    while True:
        try:
            batch = connection.recv()
        except (EOFError, OSError):
            return
        if batch is None:
            return
        answers = []
        for method, args in batch:
            try:
                answers.append((True, getattr(target, method)(*args)))
            except Exception as exc:   # handed to the parent, which raises it in order
                answers.append((False, exc))
        try:
            connection.send(answers)
        except (BrokenPipeError, OSError):
            return


class OrderedOutputs:
    """
    ``put``, ``put_rows``, ``put_call``: ``write`` and ``write_rows`` get them in that order.

    ``put_call(topic, log_time, method, *args)``'s data is ``target.method(*args)``, computed by
    the worker process when ``parallel`` (and ``fork`` exists), else at once. Call
    :meth:`finish` to write what is still pending and :meth:`close` to stop the worker.
    """

    def __init__(self, write: Callable[[str, bytes, int], None], target: Any, parallel: bool,
                 write_rows: Callable[[Any, int, int], None] | None = None):
        self._write = write
        self._write_rows = write_rows
        self._target = target
        self._queue: deque = deque()        # [topic, data or _PENDING, log_time]
        self._batch: list = []              # calls not sent yet
        self._answers: deque = deque()      # answers not written yet, in order
        self._outstanding = 0               # calls put and not yet written
        self._puts = 0
        self._held = 0                      # bytes of the messages put and not yet written
        self._connection = self._process = None
        if parallel and fork_available():
            context = multiprocessing.get_context('fork')
            self._connection, child = context.Pipe()
            self._process = context.Process(target=_serve, args=(child, target), daemon=True,
                                            name='softfinger-process-timers')
            gc.freeze()     # the worker's collector never sees (and frees) what it inherits
            try:
                self._process.start()
            finally:
                gc.unfreeze()
            child.close()

    def __enter__(self) -> 'OrderedOutputs':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def parallel(self) -> bool:
        return self._process is not None

    def put(self, topic: str, data: bytes, log_time: int) -> None:
        """Write ``data`` now, or after the messages still being computed."""
        if self._queue:
            self._queue.append((topic, data, log_time))
            self._held += len(data)
            self._puts += 1
            if self._held > MAX_HELD:       # send the calls they wait for; wait at twice that
                self._send()
                self._drain(wait_above=0 if self._held > 2 * MAX_HELD else None)
            elif self._puts >= DRAIN_EVERY:
                self._puts = 0
                self._drain(wait_above=None)
        else:
            self._write(topic, data, log_time)

    def put_rows(self, rows: Any, start: int, stop: int) -> None:
        """Write rows ``start`` to ``stop`` of ``rows`` (``write_rows``) in their turn."""
        if self._queue:
            self._queue.append((rows, start, stop))
            self._drain(wait_above=None)
        else:
            self._write_rows(rows, start, stop)

    def put_call(self, topic: str, log_time: int, method: str, *args,
                 here: bool = False) -> None:
        """
        Write what ``target.method(*args)`` returns, in this message's turn.

        Computed by the worker, or at once in this process if ``here`` (or without a worker).
        """
        if self._process is None or here:
            try:
                data = getattr(self._target, method)(*args)
            except Exception:
                self.finish()           # raised in its turn: after everything put before it
                raise
            self.put(topic, data, log_time)
            return
        self._batch.append((method, args))
        self._queue.append((topic, _PENDING, log_time))
        self._outstanding += 1
        if len(self._batch) >= BATCH:
            self._send()
        if self._outstanding > MAX_OUTSTANDING:
            self._drain(wait_above=MAX_OUTSTANDING // 2)

    def _send(self) -> None:
        if self._batch:
            self._connection.send(self._batch)
            self._batch = []

    def finish(self) -> None:
        """Write everything put so far (waiting for the worker)."""
        self._drain(wait_above=-1)

    def close(self) -> None:
        """Stop the worker (what is still pending is dropped)."""
        process, self._process = self._process, None
        if process is None:
            return
        try:
            self._connection.send(None)
        except OSError:
            pass
        self._connection.close()
        process.join(timeout=5.0)
        if process.is_alive():
            process.kill()
            process.join()
        self._queue.clear()

    def _drain(self, wait_above: int | None) -> None:
        """
        Write from the front of the queue what the worker has answered.

        It waits for the worker while more than ``wait_above`` calls are outstanding (never if
        None, until all are answered if -1).
        """
        queue, answers = self._queue, self._answers
        while queue:
            topic, data, log_time = queue[0]
            if data is _PENDING:
                if not answers:
                    waiting = wait_above is not None and self._outstanding > wait_above
                    if waiting:
                        self._send()                # what it waits for must have been sent
                    if not self._receive(waiting):
                        return
                ok, data = answers.popleft()
                self._outstanding -= 1
                if not ok:
                    queue.clear()
                    raise data
            elif topic.__class__ is str:
                self._held -= len(data)
            queue.popleft()
            if topic.__class__ is str:
                self._write(topic, data, log_time)
            else:                               # put_rows: (rows, start, stop)
                self._write_rows(topic, data, log_time)

    def _receive(self, wait: bool) -> bool:
        """Take the worker's next batch of answers, if it sent one (or wait for it)."""
        connection = self._connection
        if not wait and not connection.poll():
            return False
        try:
            self._answers.extend(connection.recv())
        except (EOFError, OSError):
            raise RuntimeError('the worker process of softfinger process ended '
                               'unexpectedly') from None
        return True
