"""Exit statuses and signals of the ``pipetrack`` command.

Light on purpose (no click, no NumPy): :func:`pipetrack.cli.main` installs
:func:`interrupt_on_signals` before anything heavy is imported, so that a
Ctrl-C or a SIGTERM while the sub-commands import ends the command like one
during a run: one line on stderr, no traceback, the shell's status for the
signal (128 + its number: 130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "HANDLED_SIGNALS",
    "Interrupted",
    "SignalInterrupt",
    "exit_status",
    "interrupt_on_signals",
    "received_signal",
    "signal_label",
]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
#: 128 + SIGINT: the shell's status of a command ended by Ctrl-C.
EXIT_INTERRUPTED = 128 + signal.SIGINT
#: 128 + SIGTERM: the shell's status of a command ended by SIGTERM.
EXIT_TERMINATED = 128 + signal.SIGTERM

#: The signals the command turns into a clean stop.
HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: The signal count at which a command that is already stopping is interrupted again.
FORCE_AFTER = 3

_received: list[signal.Signals] = []


class SignalInterrupt(KeyboardInterrupt):
    """What the handler of :func:`interrupt_on_signals` raises in the main thread.

    A ``KeyboardInterrupt``, so every place that stops cleanly on Ctrl-C
    (the tuner keeps its last checkpoint) does the same on SIGTERM.

    Parameters
    ----------
    signum
        The signal received.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signal.Signals(signum)
        super().__init__(self.signum.name)


class Interrupted(Exception):  # noqa: N818 - a control-flow outcome, not an error
    """A command ended by Ctrl-C or SIGTERM; :func:`pipetrack.cli.main` reports it.

    Parameters
    ----------
    detail
        What the user should know: what was kept and how to continue
        (e.g. "after generation 3 of 40: ...; continue with --resume").
        Empty for a plain "interrupted".
    """

    def __init__(self, detail: str = "") -> None:
        self.detail = detail
        super().__init__(detail or "interrupted")


def received_signal() -> signal.Signals | None:
    """The first signal :func:`interrupt_on_signals` caught in the current block, or None."""
    return _received[0] if _received else None


def exit_status(sig: signal.Signals | None) -> int:
    """The exit status for a command ended by ``sig`` (``None``: Ctrl-C): 128 + its number."""
    return 128 + int(signal.SIGINT if sig is None else sig)


def signal_label(sig: signal.Signals | None) -> str:
    """How the message names the signal: ``"Ctrl-C"`` for SIGINT (or ``None``), else its name."""
    return "Ctrl-C" if sig in (None, signal.SIGINT) else signal.Signals(sig).name


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.append(signal.Signals(signum))
    # the first signal stops the command; while it cleans up (kills its workers, writes
    # what it keeps) further ones are noted and let it finish, unless they insist
    if len(_received) == 1 or len(_received) >= FORCE_AFTER:
        raise SignalInterrupt(signum)


@contextmanager
def interrupt_on_signals(
    signals: tuple[signal.Signals, ...] = HANDLED_SIGNALS,
) -> Iterator[None]:
    """Raise :class:`SignalInterrupt` on the first of ``signals`` while the block runs.

    Parameters
    ----------
    signals
        The signals to handle. One this process ignores when the block starts
        (a background job started with ``nohup`` or ``&`` ignores SIGINT)
        stays ignored.

    Yields
    ------
    None

    Notes
    -----
    The second signal is noted but does not interrupt the clean-up the first
    started; the :data:`FORCE_AFTER`-th raises again (an escape from a
    clean-up that hangs). A command can install handlers of its own inside
    the block (``pipetrack analyze`` does, :func:`pipetrack.analysis.stop_on_signals`);
    on exit a handler is restored only where it is still this one. Outside
    the main thread the block runs without handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    previous: dict[signal.Signals, Any] = {}
    for sig in signals:
        old = signal.getsignal(sig)
        if old is signal.SIG_IGN:
            continue
        signal.signal(sig, _handler)
        previous[sig] = old
    try:
        yield
    finally:
        for sig, old in previous.items():
            if signal.getsignal(sig) is _handler:
                # None: a handler not installed from Python; the default is the closest
                signal.signal(sig, old if old is not None else signal.SIG_DFL)
