"""SIGINT and SIGTERM stop a run at any point, with exit 130 / 143 and nothing written; once
its outputs begin to land (:func:`finishing`) the run completes with its own exit code.

CasADi catches a KeyboardInterrupt raised while IPOPT or a rootfinder runs (it ends that solve
and the run would go on with a different answer), so the handler also records the signal, and
every solver call checks it on return (:func:`check`): the run stops there instead.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

_RECEIVED: list[int] = []
#: Set once the run's outputs begin to land (:func:`finishing`): the run is then complete,
#: and a signal from then on is recorded here without stopping it (it cannot undo what is
#: written, and exit 130 / 143 would say that nothing was).
_FINISHING: list[int] = []


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal; ``exit_code`` is 128 + its number."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        #: What the run had written when it stopped (None: nothing), for its message.
        self.written: str | None = None

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def _handler(signum, frame):
    if _FINISHING:
        _FINISHING.append(signum)
        return
    _RECEIVED.append(signum)
    raise Interrupted(signum)


def finishing() -> None:
    """The outputs begin to land: signals no longer stop the run (until the end of the
    enclosing :func:`honoured`); one that arrived before still does."""
    check()
    if not _FINISHING:
        _FINISHING.append(0)


def check() -> None:
    """Raise :class:`Interrupted` when a signal arrived (also one a solver swallowed)."""
    if _RECEIVED:
        raise Interrupted(_RECEIVED[0])


def resume() -> None:
    """Signals stop the run again after :func:`finishing` (for a phase after the outputs that
    says itself what it leaves: export's build); one that came while they landed stops it
    now."""
    late = [s for s in _FINISHING if s]
    _FINISHING.clear()
    if late:
        _RECEIVED.append(late[0])
        raise Interrupted(late[0])


class _QuietAfterSignal:
    """A text stream that drops CasADi's own line about the KeyboardInterrupt it caught (its
    IPOPT or rootfinder callback: "CasADi - <time> WARNING("KeyboardInterruptException")
    [...]"), once a signal arrived: the run's one line says what happened. CasADi writes a
    message in pieces, so a line that starts with "CasADi - " is held until its newline;
    everything else passes at once (a progress bar's carriage returns too)."""

    def __init__(self, stream):
        self._stream = stream
        self._held = None  # the CasADi line being written, or None

    def write(self, text):
        if self._held is None and not text.startswith("CasADi - "):
            return self._stream.write(text)
        self._held = (self._held or "") + text
        if "\n" in self._held:
            line, self._held = self._held, None
            if not (_RECEIVED and "KeyboardInterruptException" in line):
                self._stream.write(line)
        return len(text)

    def release(self):
        """Write a held line that never ended."""
        if self._held:
            self._stream.write(self._held)
        self._held = None

    def flush(self):
        self._stream.flush()

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextlib.contextmanager
def honoured():
    """SIGINT and SIGTERM raise :class:`Interrupted` inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _RECEIVED.clear()
    _FINISHING.clear()
    old = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    stderr = sys.stderr
    sys.stderr = _QuietAfterSignal(stderr)  # (CasADi writes its messages through sys.stderr)
    try:
        yield
    except Exception as e:
        # the handler's Interrupted can come back as another exception from a library call
        # (SWIG reports one raised while it converts a call's arguments as a
        # NotImplementedError): after a signal, any exception is the signal's
        if _RECEIVED:
            raise Interrupted(_RECEIVED[0]) from e
        raise
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if isinstance(sys.stderr, _QuietAfterSignal):
            sys.stderr.release()
        sys.stderr = stderr
        _RECEIVED.clear()
        _FINISHING.clear()
