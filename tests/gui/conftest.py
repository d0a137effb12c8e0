"""GUI test set-up: offscreen Qt, a window with scripted answers, and a guard that fails any
test leaving a thread or an active timer behind."""

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import gc  # noqa: E402
import threading  # noqa: E402

import pytest  # noqa: E402
import shiboken6  # noqa: E402
from PySide6.QtCore import QSettings, QThread, QThreadPool, QTimer  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

from disasm_gui.app.mainwindow import MainWindow  # noqa: E402
from disasm_gui.app.recovery import RecoveryStore  # noqa: E402
from disasm_gui.core.product.paths import products_dir  # noqa: E402


def _active_timers():
    found = {id(o): o for o in gc.get_objects() if isinstance(o, QTimer)}
    for w in QApplication.topLevelWidgets():
        if shiboken6.isValid(w):
            for t in w.findChildren(QTimer):
                found[id(t)] = t
    return [t for t in found.values() if shiboken6.isValid(t) and t.isActive()]


def _running_qthreads():
    return [o for o in gc.get_objects()
            if isinstance(o, QThread) and shiboken6.isValid(o) and o.isRunning() and o is not QThread.currentThread()]


@pytest.fixture(autouse=True)
def no_leftover_threads_or_timers(qapp):
    threads_before = set(threading.enumerate())
    timers_before = {id(t) for t in _active_timers()}
    yield
    qapp.processEvents()
    left = []
    threads = [t for t in threading.enumerate() if t not in threads_before and t.is_alive()]
    left += [f"thread {t.name}" for t in threads]
    left += [f"QThread {t!r}" for t in _running_qthreads()]
    pool = QThreadPool.globalInstance().activeThreadCount()
    if pool:
        left.append(f"{pool} QThreadPool workers")
    left += [f"active QTimer {t!r} (parent {t.parent()!r}, interval {t.interval()} ms)"
             for t in _active_timers() if id(t) not in timers_before]
    if left:
        pytest.fail("the test left running: " + "; ".join(left), pytrace=False)


class ScriptedPrompter:
    """Answers the window's questions without dialogs and records what it was told."""

    def __init__(self):
        self.warnings = []
        self.problem_reports = []  # (title, intro, problems)
        self.unsaved_answers = []  # answers to give, in turn; "discard" when none left
        self.asked_unsaved = 0
        self.recover_answer = "recover"
        self.asked_recover = []
        self.open_answer = None
        self.save_answer = None
        self.assembly_answer = None  # File › Import
        self.review_answer = True  # Edit › Infer unions: add the suggestions
        self.reviews = []  # (summary, details, can_add)
        self.confirm_answers = []  # answers to give to yes / cancel questions, in turn; yes when none left
        self.confirmations = []  # (title, text) asked
        self.union_answer = None  # (product, a, b) -> a SetUnion command or None

    def warn(self, title, text):
        self.warnings.append(text)

    def problems(self, title, intro, problems):
        self.problem_reports.append((title, intro, list(problems)))

    def ask_unsaved(self, name):
        self.asked_unsaved += 1
        return self.unsaved_answers.pop(0) if self.unsaved_answers else "discard"

    def ask_recover(self, recovery):
        self.asked_recover.append(recovery)
        return self.recover_answer

    def confirm(self, title, text):
        self.confirmations.append((title, text))
        return self.confirm_answers.pop(0) if self.confirm_answers else True

    def ask_union(self, product, a=None, b=None):
        return self.union_answer(product, a, b) if self.union_answer is not None else None

    def open_file(self, start):
        return self.open_answer

    def save_file(self, start):
        return self.save_answer

    def open_assembly(self, start, folder=False):
        return self.assembly_answer

    def review_inference(self, summary, details, can_add):
        self.reviews.append((summary, details, can_add))
        return self.review_answer and can_add


@pytest.fixture
def prompter():
    return ScriptedPrompter()


@pytest.fixture
def orphan():
    """orphan(store): make the autosave in a RecoveryStore look left by a process that died
    (its metadata names a pid no process has any more), as after a crash."""
    import json
    import subprocess
    import sys

    def make(store):
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        meta = next(store.directory.glob("*.json"))
        data = json.loads(meta.read_text())
        data["pid"] = dead.pid
        meta.write_text(json.dumps(data))

    return make


@pytest.fixture
def settings(tmp_path):
    return QSettings(str(tmp_path / "settings.ini"), QSettings.IniFormat)


@pytest.fixture
def make_window(qtbot, tmp_path, prompter, settings):
    """make_window(path=None) -> a shown MainWindow with scripted answers (path opened)."""

    def make(path=None, **kwargs):
        kwargs.setdefault("settings", settings)
        kwargs.setdefault("recovery", RecoveryStore(tmp_path / "recovery"))
        kwargs.setdefault("servo_costs", False)  # tests that want them say so
        kwargs.setdefault("plan_panels", False)  # the editor alone; test_planview tests the panels
        w = MainWindow(prompter=prompter, **kwargs)
        qtbot.addWidget(w)
        if path is not None:
            assert w.open_path(path, ask=False)
        w.show()
        return w

    return make


@pytest.fixture
def window(make_window):
    return make_window(products_dir() / "desktop_pc.yaml")


@pytest.fixture
def minimal_window(make_window):
    return make_window(products_dir() / "minimal.yaml")
