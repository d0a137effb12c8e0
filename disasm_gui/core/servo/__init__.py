"""The servo: camera model, Pinocchio arm, product → tasks, the IBVS loop, costs, images.

Walk: ``tasks`` (product → servo tasks) → ``servo`` (the loop, vectorised over
trajectories) → ``costs`` (batches, caches, tabulates: the cost table planning reads).
Imports ``core.product`` and ``core.progress`` only; never planning.
"""
