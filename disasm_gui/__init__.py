"""disasm-gui: robotic disassembly planning with visual-servoing costs."""

# The one place the version is written: pyproject.toml reads it (``[tool.setuptools.dynamic]``),
# so that ``disasm --version`` need not import importlib.metadata (a tenth of a start-up).
__version__ = "0.1.0"
