"""The offscreen GUI tests (a package: its module names do not clash with tests/ at the top)."""
