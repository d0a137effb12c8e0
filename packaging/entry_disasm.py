"""Entry point of the frozen ``disasm`` program (the bundle's command line)."""

import multiprocessing
import sys

from disasm_gui.cli import main

if __name__ == "__main__":
    multiprocessing.freeze_support()
    sys.exit(main())
