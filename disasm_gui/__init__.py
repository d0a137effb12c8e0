"""disasm-gui: robotic disassembly planning with visual-servoing costs."""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("disasm-gui")
except _metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.1.0"
