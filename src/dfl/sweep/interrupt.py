"""A Ctrl-C that cannot be lost, and a commit that it cannot cut in two.

Python runs the SIGINT handler in the main thread, between two bytecodes of whatever
runs there. When that is a finalizer (``__del__`` of a dask ``Future`` collected while
the sweep writes its outputs, say), the ``KeyboardInterrupt`` the handler raises is
"ignored" (printed as ``Exception ignored in: <function Future.__del__ ...>``) and the
program carries on: a sweep interrupted during its final write committed its output
directory and exited 0. :class:`InterruptLatch` replaces the handler for the duration
of a sweep by one that also remembers the signal, so that :meth:`InterruptLatch.check`
raises it again where it matters, and :meth:`InterruptLatch.hold` lets the signal
wait while the output directory is moved into place (then the sweep is complete, and
the interruption is raised after it).
"""

from __future__ import annotations

import signal
import sys
import threading

__all__ = ["InterruptLatch"]


class InterruptLatch:
    """Context manager: SIGINT raises ``KeyboardInterrupt`` as usual and sets :attr:`pending`.

    Installed only in the main thread and over Python's own SIGINT handler
    (``signal.default_int_handler``); anywhere else it does nothing and :attr:`pending`
    stays false. While it is installed, a ``KeyboardInterrupt`` that a finalizer could not
    raise is not printed as "Exception ignored" (:meth:`check` raises it).

    Attributes
    ----------
    pending : bool
        A SIGINT arrived since the latch was entered.
    """

    def __init__(self) -> None:
        self.pending = False
        self._held = False
        self._installed = False
        self._hook = sys.unraisablehook

    def __enter__(self) -> "InterruptLatch":
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            signal.signal(signal.SIGINT, self._handler)
            self._hook = sys.unraisablehook
            sys.unraisablehook = self._unraisable
            self._installed = True
        return self

    def __exit__(self, *exc) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            sys.unraisablehook = self._hook
            self._installed = False

    def _handler(self, signum, frame) -> None:
        self.pending = True
        if not self._held:
            raise KeyboardInterrupt

    def _unraisable(self, unraisable) -> None:
        if self.pending and issubclass(unraisable.exc_type, KeyboardInterrupt):
            return                                       # lost in a finalizer: check() raises it
        self._hook(unraisable)

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if a SIGINT arrived (and its own was lost on the way)."""
        if self.pending:
            raise KeyboardInterrupt

    def hold(self) -> None:
        """From now until :meth:`release`, a SIGINT only sets :attr:`pending`."""
        self._held = True

    def release(self) -> None:
        """SIGINT raises again (a SIGINT held meanwhile stays :attr:`pending`)."""
        self._held = False
