"""Run a core computation ``f(..., state=TaskState)`` in a background thread, report on the main thread.

A ``Task`` runs one call in its own thread. The computing thread never touches a Qt
object: it puts what happens (progress, partial results, the result or the exception) into
a thread-safe queue, and a ``QTimer`` of the main thread drains that queue and emits the
Task's signals. So every connected slot runs in the main thread, and progress messages are
coalesced (only the latest one per poll is shown).

Signals, all emitted on the main thread:

- ``progress(fraction, message)``, ``partial(value)``;
- exactly one of ``finished(result)``, ``failed(exception)`` (the exception carries
  ``traceback_text``), ``cancelled(result)`` (what the function returned after being
  cancelled, or None when it raised ``progress.Cancelled``);
- then ``ended()``.

A task that was cancelled from the main thread never reports ``finished``, even when its
function had already returned: a superseded result is not shown.

A ``Worker`` owns the tasks of one view: ``start(key, f, ...)`` cancels the task running
under the same key first. ``wait()`` joins every thread and delivers what is pending (the
tests use it; so does ``shutdown()`` when a window closes).

Why a Python ``threading.Thread`` and not a ``QThread``/``QThreadPool``: with PySide6 6.12
on CPython 3.11 every Python ``run()`` executed by a Qt thread (a ``QThread.run`` override,
a ``QRunnable``, a callable given to ``QThreadPool.start``) drops one reference to
``None`` too many (measured: 200 runs, ``sys.getrefcount(None)`` 200 lower), and the
interpreter aborts at exit with "Fatal Python error: none_dealloc". A Python thread does
not, and it needs no Qt object at all since results travel through the queue.
"""

from __future__ import annotations

import queue
import threading
import time
import traceback

from PySide6.QtCore import QCoreApplication, QObject, QTimer, Signal

from ..core.progress import Cancelled, TaskState

POLL_MS = 25


class _Thread(threading.Thread):
    """Calls fn(*args, state=state, **kwargs) and puts the outcome into ``out``."""

    def __init__(self, fn, args, kwargs, state: TaskState, out: queue.Queue, name: str):
        super().__init__(name=f"disasm-{name}", daemon=True)
        self._fn, self._args, self._kwargs = fn, args, kwargs
        self._state = state
        self._out = out

    def run(self):
        try:
            result = self._fn(*self._args, state=self._state, **self._kwargs)
        except Cancelled:
            self._out.put(("cancelled", None))
        except BaseException as exc:  # reported, never raised in the thread
            exc.traceback_text = traceback.format_exc()
            self._out.put(("failed", exc))
        else:
            self._out.put(("cancelled" if self._state.cancelled else "finished", result))


class Task(QObject):
    progress = Signal(float, str)
    partial = Signal(object)
    finished = Signal(object)
    failed = Signal(object)
    cancelled = Signal(object)
    ended = Signal()

    def __init__(self, fn, args=(), kwargs=None, name: str = "", parent=None):
        super().__init__(parent)
        self.name = name or getattr(fn, "__name__", "task")
        self._queue = queue.Queue()
        self.state = TaskState(
            on_progress=lambda f, m: self._queue.put(("progress", (f, m))),
            on_partial=lambda v: self._queue.put(("partial", v)),
        )
        self._thread = _Thread(fn, tuple(args), dict(kwargs or {}), self.state, self._queue, self.name)
        self._timer = QTimer(self)
        self._timer.setInterval(POLL_MS)
        self._timer.timeout.connect(self._drain)
        self._cancel_requested = False
        self._ended = False
        self.outcome = None  # "finished" | "failed" | "cancelled" once ended
        self.result = None
        self.error = None
        self.started_at = None
        self.elapsed_s = None

    # --- control (main thread) -------------------------------------------------------------
    def start(self) -> "Task":
        self.started_at = time.monotonic()
        self._thread.start()
        self._timer.start()
        return self

    def cancel(self) -> None:
        """Ask the computation to stop; it reports ``cancelled`` when it has."""
        self._cancel_requested = True
        self.state.cancel()

    def is_running(self) -> bool:
        """True until the outcome has been delivered."""
        return not self._ended

    def thread_running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the thread has ended, then deliver its signals. False on time-out."""
        if self._thread.ident is not None:
            self._thread.join(timeout_s)
        ok = not self._thread.is_alive()
        if ok:
            self._drain()
        return ok and self._ended

    # --- delivery (main thread) ------------------------------------------------------------
    def _drain(self) -> None:
        if self._ended:
            return
        last_progress = None
        while True:
            try:
                kind, value = self._queue.get_nowait()
            except queue.Empty:
                break
            if kind == "progress":
                last_progress = value
                continue
            if last_progress is not None:
                self.progress.emit(*last_progress)
                last_progress = None
            if kind == "partial":
                if not self._cancel_requested:
                    self.partial.emit(value)
                continue
            # the outcome: the thread has put its last message
            self._thread.join()
            self._finish(kind, value)
            return
        if last_progress is not None and not self._cancel_requested:
            self.progress.emit(*last_progress)

    def _finish(self, kind, value) -> None:
        self._timer.stop()
        self._ended = True
        self.elapsed_s = time.monotonic() - (self.started_at or time.monotonic())
        if kind == "finished" and self._cancel_requested:
            kind = "cancelled"
        self.outcome = kind
        if kind == "failed":
            self.error = value
            self.failed.emit(value)
        else:
            self.result = value
            (self.finished if kind == "finished" else self.cancelled).emit(value)
        self.ended.emit()


class Worker(QObject):
    """The background tasks of one view, at most one per key."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self._tasks = {}  # key -> Task (the latest started under that key)
        self._all = []  # every task not yet ended

    def start(self, key: str, fn, *args, **kwargs) -> Task:
        """Run fn(*args, state=..., **kwargs) in the background, cancelling ``key``'s last task."""
        self.cancel(key)
        task = Task(fn, args, kwargs, name=key, parent=self)
        self._tasks[key] = task
        self._all.append(task)
        task.ended.connect(lambda t=task: self._forget(t))
        return task.start()

    def task(self, key: str):
        """The latest task started under key (running or not), or None."""
        return self._tasks.get(key)

    def is_busy(self, key: str | None = None) -> bool:
        if key is None:
            return any(t.is_running() for t in self._all)
        t = self._tasks.get(key)
        return t is not None and t.is_running()

    def cancel(self, key: str | None = None) -> None:
        """Cancel the task under key, or every task."""
        if key is None:
            for t in list(self._all):
                t.cancel()
            return
        t = self._tasks.get(key)
        if t is not None and t.is_running():
            t.cancel()

    def running(self) -> list:
        """Tasks whose thread is still running or whose outcome is not delivered yet."""
        return [t for t in self._all if t.is_running() or t.thread_running()]

    def wait(self, timeout_s: float | None = None) -> bool:
        """Join every task's thread and deliver its outcome. False if one did not end in time."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        ok = True
        while True:
            pending = [t for t in self._all if t.is_running()]
            if not pending:
                break
            for t in pending:
                left = None if deadline is None else max(0.0, deadline - time.monotonic())
                if not t.wait(left):
                    ok = False
            if not ok:
                break
            # slots run by the outcomes may have started new tasks: loop until quiet
            QCoreApplication.sendPostedEvents()
        return ok

    def shutdown(self, timeout_s: float | None = 10.0) -> bool:
        """Cancel everything and wait for it (a window closing)."""
        self.cancel()
        return self.wait(timeout_s)

    def _forget(self, task: Task) -> None:
        if task in self._all:
            self._all.remove(task)
