"""A work-around for a reference-count bug in PySide6 6.12 (seen with Python 3.11).

``SignalInstance.emit()`` and ``.disconnect()`` return ``True``/``False`` without a new
reference. Where bools are not immortal (Python < 3.12), every call called from Python
costs one reference to ``True``, and after a few thousand the interpreter aborts with
"bool_dealloc: deallocating True or False". Signals emitted by Qt itself are not affected.

Code in this package emits through ``emit(signal, ...)`` and disconnects through
``disconnect(signal, slot)``; they give the lost reference back, and only when a probe run
once at import shows the bug, so a fixed PySide6 needs no change here.
"""

from __future__ import annotations

import ctypes
import sys

from PySide6.QtCore import QObject, Signal

_incref = ctypes.pythonapi.Py_IncRef
_incref.argtypes = [ctypes.py_object]
_incref.restype = None


class _Probe(QObject):
    ping = Signal()


def _loses_reference(call, n=16) -> bool:
    """True when each of n calls (result thrown away) costs one reference to its result."""
    probe = _Probe()
    result = call(probe)
    if not isinstance(result, bool):
        return False
    before = sys.getrefcount(result)
    for _ in range(n - 1):
        call(probe)
    lost = before - sys.getrefcount(result)
    for _ in range(max(lost, 0) + 1):  # give back what the probe itself cost
        _incref(result)
    return lost >= n - 1


def _connect_disconnect(probe):
    def slot():
        pass

    probe.ping.connect(slot)
    return probe.ping.disconnect(slot)


EMIT_LOSES_REFERENCE = _loses_reference(lambda p: p.ping.emit())
DISCONNECT_LOSES_REFERENCE = _loses_reference(_connect_disconnect)


def emit(signal, *args):
    """``signal.emit(*args)`` without the reference-count bug."""
    result = signal.emit(*args)
    if EMIT_LOSES_REFERENCE and isinstance(result, bool):
        _incref(result)
    return result


def disconnect(signal, slot):
    """``signal.disconnect(slot)`` without the reference-count bug."""
    result = signal.disconnect(slot)
    if DISCONNECT_LOSES_REFERENCE and isinstance(result, bool):
        _incref(result)
    return result
