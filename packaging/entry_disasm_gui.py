"""Entry point of the frozen ``disasm-gui`` program (the Qt app)."""

import multiprocessing
import sys

from disasm_gui.app.main import main

if __name__ == "__main__":
    multiprocessing.freeze_support()
    sys.exit(main())
