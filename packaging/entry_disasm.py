"""Entry point of the frozen ``disasm`` program (the bundle's command line)."""

import multiprocessing

from disasm_gui.cli import program

if __name__ == "__main__":
    multiprocessing.freeze_support()
    program()
