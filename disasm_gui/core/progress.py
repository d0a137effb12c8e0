"""The state object long computations take (Orange3 style): progress, partial result, cancel.

A computation is a plain function ``f(..., state=None)``. It calls ``state.progress(...)``
now and then, ``state.set_partial(...)`` when it has something worth showing, and returns
early (with what it has) when ``state.cancelled`` is true. The GUI runs such functions
through one small worker wrapper; tests pass a ``TaskState`` (or nothing).
"""

from __future__ import annotations

import threading


class Cancelled(Exception):
    """Raised by ``TaskState.check()`` inside a computation that was cancelled."""


class TaskState:
    """Thread-safe progress/cancellation holder. Callbacks run in the computing thread."""

    def __init__(self, on_progress=None, on_partial=None):
        self._cancel = threading.Event()
        self._on_progress = on_progress
        self._on_partial = on_partial
        self.fraction = 0.0
        self.message = ""
        self.partial = None

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    def cancel(self) -> None:
        self._cancel.set()

    def check(self) -> None:
        if self._cancel.is_set():
            raise Cancelled()

    def progress(self, fraction: float, message: str = "") -> None:
        self.fraction = max(0.0, min(1.0, float(fraction)))
        self.message = message
        if self._on_progress is not None:
            self._on_progress(self.fraction, message)

    def set_partial(self, result) -> None:
        self.partial = result
        if self._on_partial is not None:
            self._on_partial(result)


def ensure_state(state) -> TaskState:
    return state if state is not None else TaskState()
