"""Ctrl-C and SIGTERM (e.g. a SLURM pre-emption) stop a training run cleanly.

The first SIGINT/SIGTERM only sets a flag: the loop finishes the gradient update it is
in, writes a checkpoint, shuts the collector down and exits with 130 (SIGINT) or 143
(SIGTERM). A second signal raises ``KeyboardInterrupt`` at once (the loop's
``except KeyboardInterrupt`` still checkpoints). Raising inside TorchRL's collector code
on the first signal is what this avoids: an exception in the middle of the collector's
pipe/queue protocol left one run waiting on a queue forever (session 2).

Worker processes are started with SIGINT blocked (``workers_ignore_sigint``), so a
terminal's Ctrl-C, which reaches the whole process group, stops only the learner, which
then shuts the workers down in order. A SIGINT that reaches the learner while the
workers start is not lost: it is delivered when they have started (it was once, when
SIGINT was ignored there instead of blocked).
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

log = logging.getLogger("runway_rl.train")

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


class StopRequested(SystemExit):
    """Raised after the checkpoint of an interrupted run; its code is the exit status."""


class GracefulStop:
    """Context: ``.requested`` becomes the signal number after the first SIGINT/SIGTERM."""

    def __init__(self):
        self.requested: int | None = None
        self._previous: dict = {}

    def _handle(self, signum, frame):  # the signal handler signature
        if self.requested is not None:
            raise KeyboardInterrupt
        self.requested = signum
        log.warning("%s received: finishing the current update, then checkpoint and exit "
                    "(send it again to stop at once)", signal.Signals(signum).name)

    def __enter__(self) -> GracefulStop:  # noqa: PYI034 - Python 3.10 has no typing.Self
        if threading.current_thread() is threading.main_thread():
            for sig in EXIT_CODES:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.requested, 1)


@contextlib.contextmanager
def workers_ignore_sigint():
    """Processes started inside never receive SIGINT; this process still does.

    SIGINT is blocked (not ignored) in this thread meanwhile: the signal mask is
    inherited across fork and exec, so spawned workers (and a Ray cluster started
    here) keep it blocked — a Ctrl-C stays pending there forever — while a SIGINT sent
    here meanwhile is delivered to the handler on leaving (an ignored one was lost).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
