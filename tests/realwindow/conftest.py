"""The real-window suite: the app in a real X server (Xvfb with a window manager), where
offscreen Qt hides layout, shortcut, tooltip and OpenGL bugs.

Not part of the default (offscreen) run: it runs when DISASM_REAL_WINDOW=1, as `.ci/run`
does under `xvfb-run` (see README, "Tests in a real window"). There, a missing display or
OpenGL is a failure, not a skip, so CI cannot pass without running these tests.
"""

import os

import pytest

REAL = os.environ.get("DISASM_REAL_WINDOW") == "1"

if REAL:
    os.environ["QT_QPA_PLATFORM"] = "xcb"
    # as disasm_gui.app.main does: the 3D views of successive tests share GL resources
    # (pyqtgraph keeps shader programs per class); must be set before the QApplication exists
    from PySide6.QtCore import QCoreApplication, Qt

    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)


def pytest_collection_modifyitems(config, items):
    if REAL:
        if not os.environ.get("DISPLAY"):
            raise pytest.UsageError("DISASM_REAL_WINDOW=1 needs an X display (run under xvfb-run)")
        return
    skip = pytest.mark.skip(reason="real-window suite: run with DISASM_REAL_WINDOW=1 under xvfb-run")
    for item in items:
        if "realwindow" in str(item.fspath):
            item.add_marker(skip)


@pytest.fixture(scope="session", autouse=True)
def window_manager():
    """An openbox window manager on the X display for the whole real-window run (maximize,
    restore and window geometry need one); nothing when the suite is skipped."""
    if not REAL:
        yield None
        return
    import shutil
    import subprocess
    import time

    if shutil.which("openbox") is None:
        raise pytest.UsageError("the real-window suite needs openbox (apt-get install openbox)")
    proc = subprocess.Popen(["openbox", "--sm-disable"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    yield proc
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
