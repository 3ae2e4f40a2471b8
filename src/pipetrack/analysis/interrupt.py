"""Interruption handling: Ctrl-C and SIGTERM end a run cleanly.

Inside :func:`stop_on_signals`, SIGINT and SIGTERM do not raise in the
middle of a write: they ask the analysis to stop after the frame in
progress, so every record written is complete, the annotated video is
finalised and the summary is written. A run that does not stop (a source
stuck in a read) can still be aborted: the ``force_after``-th signal raises
:class:`KeyboardInterrupt`.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import FrameType
from typing import Protocol

__all__ = ["Stoppable", "stop_on_signals"]


class Stoppable(Protocol):
    """Anything with a thread-safe ``stop(reason)``, like :class:`~pipetrack.analysis.Analysis`."""

    def stop(self, reason: str = "stop") -> None: ...


@contextmanager
def stop_on_signals(
    run: Stoppable,
    *,
    signals: Sequence[signal.Signals] = (signal.SIGINT, signal.SIGTERM),
    force_after: int = 3,
    ignore_after_stop: bool = False,
) -> Iterator[list[str]]:
    """Turn the given signals into ``run.stop(name)`` while the block runs.

    Parameters
    ----------
    run
        What to stop.
    signals
        The signals to catch.
    force_after
        The signal count at which the handler raises ``KeyboardInterrupt``
        instead (an escape from a run that does not stop).
    ignore_after_stop
        If a signal stopped the run, ignore these signals after the block
        instead of restoring the previous handlers: for a command whose
        outputs are complete and which only has to exit, so that a repeated
        Ctrl-C or a SIGTERM right after the first does not kill it with a
        signal status.

    Yields
    ------
    list of str
        The names of the signals received so far, in order.

    Notes
    -----
    Signal handlers can only be installed from the main thread; elsewhere
    the block runs without them. The previous handlers are restored on exit
    (unless ``ignore_after_stop`` and a signal was received).
    """
    received: list[str] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        received.append(name)
        run.stop(name)
        if len(received) >= force_after:
            raise KeyboardInterrupt(f"{name}: {len(received)} signals, aborting")

    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield received
    finally:
        for sig, old in previous.items():
            if ignore_after_stop and received:
                signal.signal(sig, signal.SIG_IGN)
            else:
                signal.signal(sig, old if old is not None else signal.SIG_DFL)
