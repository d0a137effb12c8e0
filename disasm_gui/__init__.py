"""disasm-gui: robotic disassembly planning with visual-servoing costs."""

import os as _os
import sys as _sys

# The one place the version is written: pyproject.toml reads it (``[tool.setuptools.dynamic]``),
# so that ``disasm --version`` need not import importlib.metadata (a tenth of a start-up).
__version__ = "0.1.0"


def _interrupted_during_start_up(signum, frame):  # pragma: no cover - exercised by a subprocess test
    name = "disasm-gui" if _os.path.basename(_sys.argv[0] if _sys.argv else "").startswith("disasm-gui") else "disasm"
    _os.write(2, f"{name}: interrupted\n".encode())
    _os._exit(130)


def _guard_start_up() -> None:
    """Ctrl+C while the ``disasm``/``disasm-gui`` programs import (before their ``main``
    has its own guard) ends them with "interrupted" and 130, not a traceback. Only for
    those programs: importing the package elsewhere (tests, a notebook) changes nothing.
    ``main`` puts Python's own handler back once it runs under its guard."""
    import signal

    prog = _os.path.basename(_sys.argv[0]) if _sys.argv else ""
    if prog not in ("disasm", "disasm-gui", "-m", "cli.py"):
        return
    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, _interrupted_during_start_up)
    except ValueError:  # not the main thread
        pass


_guard_start_up()
