"""The real-window suite (a package: its module names do not clash with tests/gui/)."""
