"""The Qt desktop app: a thin layer over the core (every edit a core command, every view a
model over core data). All Qt code of the project lives in this package."""
