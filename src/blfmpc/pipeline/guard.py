"""Signal guard of the entry points (standard library only, so it can be installed before any
heavy import or Hydra): SIGINT and SIGTERM raise `Interrupted` (a ``KeyboardInterrupt``,
so a broad ``except Exception`` in a library cannot turn it into a bogus error), the flag stays
set so the entry point reports exit 130 even if some code swallowed the exception, and
`signals_blocked` defers both signals over a commit that must not be split.

Test hook (readiness handshake, no fixed sleeps): with ``BLFMPC_PAUSE_AT=<point>`` and
``BLFMPC_PAUSE_FILE=<path>`` in the environment, `checkpoint` at that named point writes
``<path>`` (``{pid}`` in it is replaced by the process id) and waits there (up to 120 s, or until
the file ``BLFMPC_PAUSE_RELEASE`` exists) so a test can act at a known moment.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time

EXIT_INTERRUPTED = 130
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_state = {"installed": False, "signal": None, "committed": None, "detail": None, "defer": 0, "pending": None}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``args[0]`` is the signal's name."""


def _handler(signum, frame):  # noqa: ARG001
    name = signal.Signals(signum).name
    _state["signal"] = name
    if _state["defer"]:  # inside signals_blocked: delivered to another thread (BLAS workers) -- defer
        _state["pending"] = name
        return
    raise Interrupted(name)


def _excepthook(exc_type, exc, tb):
    """An interruption that escapes the module's top level (a signal during its imports): one
    line, exit 130; anything else goes to the previous hook."""
    if issubclass(exc_type, KeyboardInterrupt):
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
            sys.stderr.write(interrupt_message() + "\n")
            sys.stderr.flush()
        finally:
            os._exit(EXIT_INTERRUPTED)
    _previous_hook(exc_type, exc, tb)


_previous_hook = sys.excepthook


def install() -> None:
    """Make SIGINT and SIGTERM raise `Interrupted` from now on (main thread only), and
    make an interruption that escapes the entry module exit 130 with one line."""
    for sig in SIGNALS:
        signal.signal(sig, _handler)
    sys.excepthook = _excepthook
    _state["installed"] = True


def interrupted() -> str | None:
    """The name of the signal received since `install`, else None."""
    return _state["signal"]


def mark_committed(where: str | None) -> None:
    """Record that outputs were committed to ``where`` (changes the interruption message)."""
    _state["committed"] = where


def note_interrupted(detail: str) -> None:
    """Record where a run was stopped (a simulation that caught the signal itself)."""
    _state["detail"] = detail


def interrupt_message() -> str:
    """The one line printed on exit 130."""
    sig = _state["signal"] or "signal"
    where = f" at {_state['detail']}" if _state["detail"] else ""
    if _state["committed"]:
        return f"interrupted ({sig}) after the outputs were committed: {_state['committed']} is complete"
    return f"interrupted ({sig}){where}: nothing was written, previous results were left intact"


@contextlib.contextmanager
def signals_blocked():
    """Defer SIGINT and SIGTERM inside the block: blocked in this thread (``pthread_sigmask``)
    and, since the kernel may hand a process-directed signal to another thread (BLAS workers)
    whose Python-level handler then runs here anyway, recorded by the handler instead of raised.
    A signal that arrived meanwhile is raised when the block ends."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a signal pending on this thread runs the handler now
        if not _state["defer"] and _state["pending"] and _state["installed"]:
            name, _state["pending"] = _state["pending"], None
            raise Interrupted(name)


def stop_requested() -> str | None:
    """For a loop's ``should_stop`` poll inside `signals_blocked`/`deferred`: the
    name of a signal that arrived and is waiting, else None."""
    return _state["pending"]


@contextlib.contextmanager
def deferred():
    """Like `signals_blocked` but without the thread mask: SIGINT/SIGTERM are recorded
    (see `stop_requested`) and raised as `Interrupted` when the block ends; for a
    simulation loop that polls ``should_stop``."""
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1
        if not _state["defer"] and _state["pending"] and _state["installed"]:
            name, _state["pending"] = _state["pending"], None
            raise Interrupted(name)


def checkpoint(point: str) -> None:
    """Test hook: pause at ``point`` when ``BLFMPC_PAUSE_AT`` names it (see the module doc)."""
    if os.environ.get("BLFMPC_PAUSE_AT") != point:
        return
    marker = os.environ.get("BLFMPC_PAUSE_FILE", "").replace("{pid}", str(os.getpid()))
    release = os.environ.get("BLFMPC_PAUSE_RELEASE")
    if marker:
        with open(marker, "w") as fh:
            fh.write(f"{os.getpid()} {point}\n")
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        if release and os.path.exists(release):
            return
        if _state["defer"] and (_state["pending"] or set(SIGNALS) & signal.sigpending()):
            return  # blocked (inside a commit): go on, the signal is delivered when the block ends
        time.sleep(0.01)  # unblocked signals interrupt the sleep through the handler


def run_main(main, argv=None) -> int:
    """Call ``main(argv)`` and map an interruption (however it surfaced) to exit 130 and one
    line on stderr."""
    try:
        code = main(argv)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except SystemExit as exc:  # argparse and friends
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if _state["signal"] is not None or code == EXIT_INTERRUPTED:
        try:
            with signals_blocked():
                print(interrupt_message(), file=sys.stderr, flush=True)
        except Exception:  # noqa: BLE001 -- stderr closed: nothing more to say
            pass
        return EXIT_INTERRUPTED
    return code


def entry(main) -> None:
    """``if __name__ == "__main__": guard.entry(main)``: exit with `run_main`'s code."""
    try:
        code = run_main(main)
    except KeyboardInterrupt:  # a second signal while reporting the first
        code = EXIT_INTERRUPTED
    sys.exit(code)
