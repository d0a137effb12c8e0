"""The background worker: signals on the main thread, cancel, failure, supersede, no thread left."""

import sys
import threading
import time

import pytest

from disasm_gui.app.worker import Task, Worker


@pytest.fixture
def worker(qtbot):
    before = threading.active_count()
    w = Worker()
    yield w
    w.shutdown(10.0)
    assert w.running() == []
    assert threading.active_count() == before  # no thread left running


def count_to(n, state=None, pause=0.0):
    """Sums 0..n-1, reporting progress and a partial sum every 10 numbers."""
    total = 0
    for i in range(n):
        if state.cancelled:
            return ("stopped at", i)
        total += i
        if i % 10 == 0:
            state.progress(i / n, f"{i}/{n}")
            state.set_partial(total)
        if pause:
            time.sleep(pause)
    return total


def test_result_progress_and_partial_arrive_on_the_main_thread(qtbot, worker):
    main = threading.get_ident()
    seen = {"progress": [], "partial": [], "threads": set()}

    def on_progress(fraction, message):
        seen["progress"].append((fraction, message))
        seen["threads"].add(threading.get_ident())

    def on_partial(value):
        seen["partial"].append(value)
        seen["threads"].add(threading.get_ident())

    computing = []

    def work(n, state=None):
        computing.append(threading.get_ident())
        return count_to(n, state, pause=0.001)

    task = worker.start("sum", work, 200)
    task.progress.connect(on_progress)
    task.partial.connect(on_partial)
    with qtbot.waitSignal(task.finished, timeout=10000) as blocker:
        pass
    assert blocker.args == [sum(range(200))]
    assert task.outcome == "finished" and task.result == sum(range(200))
    assert computing and computing[0] != main  # computed elsewhere
    assert seen["threads"] <= {main}  # delivered here
    assert seen["partial"], "partial results are delivered"
    # partials are the running sums at multiples of 10, in order
    expected = [sum(range(i + 1)) for i in range(0, 200, 10)]
    assert seen["partial"] == expected  # every partial, in order (only progress is coalesced)
    assert all(0.0 <= f <= 1.0 for f, _ in seen["progress"])
    assert not task.thread_running()


def test_cancel_stops_the_computation(qtbot, worker):
    task = worker.start("long", count_to, 10**9, pause=0.0005)
    qtbot.waitUntil(lambda: task.state.fraction > 0 or task.state.partial is not None, timeout=5000)
    finished = []
    task.finished.connect(finished.append)
    with qtbot.waitSignal(task.cancelled, timeout=5000) as blocker:
        task.cancel()
    value = blocker.args[0]
    assert value[0] == "stopped at" and 0 < value[1] < 10**9
    assert task.outcome == "cancelled" and finished == []
    assert not task.thread_running()


def test_raising_cancelled_reports_cancelled_with_none(qtbot, worker):
    def stops(state=None):
        while not state.cancelled:
            time.sleep(0.001)
        state.check()

    task = worker.start("x", stops)
    with qtbot.waitSignal(task.cancelled, timeout=5000) as blocker:
        task.cancel()
    assert blocker.args == [None]


def test_an_exception_is_reported_not_raised(qtbot, worker):
    def broken(state=None):
        raise ValueError("bad input at servo.gain")

    task = worker.start("bad", broken)
    with qtbot.waitSignal(task.failed, timeout=5000) as blocker:
        pass
    exc = blocker.args[0]
    assert isinstance(exc, ValueError) and "servo.gain" in str(exc)
    assert "ValueError" in exc.traceback_text
    assert task.outcome == "failed"


def test_starting_under_the_same_key_supersedes_the_running_task(qtbot, worker):
    first = worker.start("plan", count_to, 10**9, pause=0.0005)
    first_finished = []
    first.finished.connect(first_finished.append)
    second = worker.start("plan", count_to, 100)
    assert first.state.cancelled  # cancelled by the second start
    with qtbot.waitSignal(second.finished, timeout=10000):
        pass
    assert worker.wait(10.0)
    assert first.outcome == "cancelled" and first_finished == []
    assert second.result == sum(range(100))
    assert worker.task("plan") is second


def test_a_result_cancelled_before_delivery_is_not_shown(qtbot, worker):
    """The function has returned, but the main thread cancels before the poll delivers it."""
    done = threading.Event()

    def quick(state=None):
        done.set()
        return 42

    task = worker.start("q", quick)
    done.wait(5.0)
    task._thread.join()  # returned; outcome queued but not delivered (no event loop ran)
    assert task.is_running()
    task.cancel()
    finished, cancelled = [], []
    task.finished.connect(finished.append)
    task.cancelled.connect(cancelled.append)
    assert task.wait(5.0)
    assert finished == [] and cancelled == [42]


def test_wait_delivers_every_outcome_and_leaves_no_thread(qtbot):
    w = Worker()
    tasks = [w.start(f"k{i}", count_to, 50 + i) for i in range(4)]
    assert w.wait(10.0)
    assert [t.result for t in tasks] == [sum(range(50 + i)) for i in range(4)]
    assert w.running() == [] and not any(t.thread_running() for t in tasks)


def test_a_task_can_be_used_alone(qtbot):
    task = Task(lambda a, b, state=None: a * b, (6, 7))
    with qtbot.waitSignal(task.ended, timeout=5000):
        task.start()
    assert task.result == 42 and not task.thread_running()



def test_many_tasks_keep_none_refcount(qtbot, worker):
    """Regression: a Python run() in a QThread lost one reference to None per run (PySide6 6.12)."""
    before = sys.getrefcount(None)
    for i in range(100):
        worker.start(f"k{i % 5}", lambda state=None: None)
        worker.wait(10.0)
    assert sys.getrefcount(None) > before - 50
