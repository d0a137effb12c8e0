"""Ctrl+C held back while code runs that must not be cut half-way.

A KeyboardInterrupt raised inside numba while it imports, or while it reads a compiled kernel
from its cache, leaves LLVM's objects half built: the process then crashes as it exits
(status -11), prints "Exception ignored" for a callback LLVM made into Python, or loses the
interrupt. Inside ``held()`` a SIGINT is only noted; the block runs to its end and the
KeyboardInterrupt is raised there (loading a kernel from the cache takes a fraction of a
second). Only in the main thread (the only one Python's signal handlers run in) and only where
Python's own handler is in place: under any other handler (the app's, a test's, a nested
``held()``) it changes nothing.

``caused_by_interrupt`` tells an error that a KeyboardInterrupt became (Python wraps one raised
in a class's ``__set_name__``, as a dataclass field is made, in a RuntimeError) from others;
``forget_handled_interrupt`` is what the programs call once they have caught one.
Imports nothing of the core.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


@contextmanager
def held():
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    noted = []
    signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if noted:
        raise KeyboardInterrupt


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a KeyboardInterrupt or was raised because of one (its causes and
    contexts, followed to their start)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def forget_handled_interrupt() -> None:
    """Tell Python that the KeyboardInterrupt just caught was handled. When one comes out of
    code Python ran from a string (``exec``/``eval`` of text: a dataclass being made, a
    namedtuple, as modules import), CPython notes it as unhandled, and when the program was
    started as ``python -m disasm_gui.cli`` it then ends the process with SIGINT (status -2)
    after the exit status 130 was chosen. Evaluating a string clears that note."""
    eval("None")
