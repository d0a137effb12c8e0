"""``disasm-gui [FILE] [--screenshot OUT.png]``: the desktop app's entry point."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import __version__

APP_NAME = "disasm-gui"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="disasm-gui", description="Robotic disassembly planning: the desktop app.")
    parser.add_argument("file", nargs="?", help="a product file (default: the bundled products/desktop_pc.yaml)")
    parser.add_argument("--screenshot", metavar="OUT.png",
                        help="lay the window out offscreen, write it as a PNG and exit")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser


def display_problem(environ=None, platform=None, find_library=None):
    """Why Qt could not open a window here (a message for the user), or None.

    Without this check a missing display or a missing libxcb-cursor0 makes Qt abort the
    process with a core dump instead of a sentence."""
    import ctypes.util

    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    find_library = ctypes.util.find_library if find_library is None else find_library
    if platform != "linux" or environ.get("QT_QPA_PLATFORM"):
        return None
    if not environ.get("DISPLAY") and not environ.get("WAYLAND_DISPLAY"):
        return ("no display: DISPLAY and WAYLAND_DISPLAY are unset. Run it on a desktop, under "
                "a virtual screen (xvfb-run disasm-gui), or lay the window out offscreen with "
                "--screenshot OUT.png")
    if not environ.get("WAYLAND_DISPLAY") and find_library("xcb-cursor") is None:
        return ("Qt's X11 platform plugin needs libxcb-cursor0, which is not installed: "
                "sudo apt-get install libxcb-cursor0")
    return None


def recovery_dir() -> Path:
    from PySide6.QtCore import QStandardPaths

    base = QStandardPaths.writableLocation(QStandardPaths.AppDataLocation)
    return Path(base or Path.home() / ".disasm-gui") / "recovery"


def offer_recovery(window, store) -> bool:
    """Offer autosaves left by a crash; True when one was opened."""
    from ..core.document import Document
    from ..core.product.problems import Problem
    from ..core.loading import read_product

    for rec in store.pending():
        answer = window.prompter.ask_recover(rec)
        if answer == "discard":
            store.discard(rec)
            continue
        if answer != "recover":
            continue
        base_dir = os.path.dirname(rec.original) if rec.original else None
        try:  # an autosave of a product with problems (being fixed) recovers with them
            product, problems = read_product(rec.raw(), str(rec.text_path), base_dir)
        except (OSError, ValueError) as exc:
            product, problems = None, [Problem(str(exc), "", str(rec.text_path))]
        if product is None:
            kept = store.set_aside(rec)  # shown once: not offered again at the next start
            where = f"It is kept as {kept} and will not be offered again." if kept else ""
            window.prompter.problems("Cannot recover",
                                     f"The autosave {rec.text_path} cannot be read. {where}", problems)
            continue
        product.source = rec.original
        doc = Document(product, rec.original, file_problems=problems)
        doc.mark_modified()
        window.open_document(doc)
        store.discard(rec)
        window.autosave()
        return True
    return False


def main(argv=None) -> int:
    """The app; Ctrl+C while it starts (the Qt imports take a while) ends it with
    'disasm-gui: interrupted' and exit 130, as the command line does, not a traceback."""
    from ..cli import _restore_sigint
    from ..core.interrupts import caused_by_interrupt, forget_handled_interrupt

    try:
        _restore_sigint()
        return _main(argv)
    except Exception as exc:
        if not caused_by_interrupt(exc):  # a Ctrl+C that Python wrapped (in a RuntimeError, as a class was made)
            raise
    except KeyboardInterrupt:
        pass
    forget_handled_interrupt()
    print("disasm-gui: interrupted", file=sys.stderr)
    return 130


def _main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.screenshot:
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    problem = display_problem()
    if problem:
        print(f"disasm-gui: {problem}", file=sys.stderr)
        return 2
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    from ..core.product.paths import default_product
    from ..core.product.problems import ProductError
    from ..core.loading import load_product
    from .icons import icon
    from .mainwindow import MainWindow
    from .recovery import RecoveryStore

    from PySide6.QtCore import QCoreApplication, Qt

    # pyqtgraph's OpenGL items keep their shader programs per class: every GL widget (the 3D
    # view, in each window) must share one set of GL resources. Only takes effect before the
    # QApplication exists.
    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    app = QApplication.instance() or QApplication([sys.argv[0]])
    if not args.screenshot:
        from ..core import warmup

        warmup.warm_cache_elsewhere()  # a fresh install: the compiled servo loop, checks and bounds
    app.setOrganizationName(APP_NAME)
    app.setApplicationName(APP_NAME)
    app.setApplicationVersion(__version__)
    app.setWindowIcon(icon("app"))
    if args.screenshot:
        path = args.file or str(default_product())
        try:
            load_product(path)  # problems go to stderr, one a line, like `disasm validate`
        except ProductError as exc:
            for p in exc.problems:
                print(p, file=sys.stderr)
            return 2
        window = MainWindow(settings=None, recovery=None)
        window.open_path(path, ask=False)
        ok = window.screenshot(args.screenshot)
        window.close()
        if not ok:
            print(f"disasm-gui: cannot write {args.screenshot}", file=sys.stderr)
            return 2
        print(args.screenshot)
        return 0

    window = open_window(args.file, settings=QSettings(), recovery=RecoveryStore(recovery_dir()))  # noqa: F841 (kept alive)
    return app.exec()


def open_window(path=None, settings=None, recovery=None, prompter=None):
    """A shown main window on path (default: the bundled desktop PC), after offering any
    autosave a crash left behind."""
    from ..core.product.paths import default_product
    from .mainwindow import MainWindow

    window = MainWindow(settings=settings, recovery=recovery, prompter=prompter)
    window.show()
    if recovery is None or not offer_recovery(window, recovery):
        window.open_path(path or str(default_product()), ask=False)
    return window


if __name__ == "__main__":
    sys.exit(main())
