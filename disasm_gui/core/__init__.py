"""The headless core of disasm-gui. Never imports Qt (tests/test_core_headless.py proves it)."""
