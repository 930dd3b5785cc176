"""Interrupts that stop a run between chunks, never inside a CasADi call.

A ``KeyboardInterrupt`` raised while CasADi converts its arguments comes out
as a ``NotImplementedError`` ("Wrong number or type of arguments"), and one
raised inside a compiled call cannot be handled at all. So while a run goes,
SIGINT (and, under the CLI, SIGTERM) only *request* a stop; the run front
checks the request after every chunk and stops there with the partial result
(:class:`~workbench.errors.RunInterrupted`). A second signal stops at once.

:func:`deferred_signals` holds SIGINT and SIGTERM back while files are being
written and acts on them afterwards (an interrupt inside h5py's writer could
otherwise be swallowed, or leave a half-written file).
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_requested: list[int] = []


class Stop(KeyboardInterrupt):
    """A requested stop, raised at a safe point; ``signum`` is the signal that asked for it."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"stopped by {signal.Signals(signum).name}")


def request(signum, frame) -> None:
    """Signal handler: the first signal asks for a stop at the next safe point, a second one stops now."""
    if _requested:
        raise Stop(_requested[0])
    _requested.append(signum)


def check() -> None:
    """Raise :class:`Stop` if a stop was requested (call at a safe point: between chunks, between cases)."""
    if _requested:
        raise Stop(_requested[0])


def pending() -> int | None:
    """The signal of a requested stop, or None."""
    return _requested[0] if _requested else None


@contextmanager
def soft_interrupts(signals=(signal.SIGINT,)) -> Iterator[None]:
    """Inside the block the signals request a stop (:func:`request`) instead of raising where they land.

    Only in the main thread, and only for signals whose handler is Python's default (or already this one);
    on leaving, the previous handlers are back and the request is cleared.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    installed = {}
    for s in signals:
        current = signal.getsignal(s)
        if current in (signal.default_int_handler, signal.SIG_DFL, request):
            installed[s] = current
            signal.signal(s, request)
    outermost = not any(h is request for h in installed.values())
    try:
        yield
    finally:
        for s, handler in installed.items():
            signal.signal(s, handler)
        if outermost:
            _requested.clear()


@contextmanager
def deferred_signals(signals=(signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold the signals back inside the block; re-deliver the first one received when it ends."""
    received: list[int] = []
    previous = {s: signal.getsignal(s) for s in signals}

    def hold(signum, frame):
        received.append(signum)

    for s in signals:
        signal.signal(s, hold)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if received:
            os.kill(os.getpid(), received[0])
