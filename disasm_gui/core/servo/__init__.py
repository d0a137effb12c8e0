"""The servo: camera model, Pinocchio arm, product → tasks, the IBVS loop, costs, images.

Walk: ``tasks`` (product → servo tasks) → ``servo`` (the loop, vectorised over
trajectories) → ``costs`` (batches, caches, tabulates: the cost table planning reads).
Imports ``core.product``, ``core.geometry``, ``core.progress``, ``core.numbacache``
(where numba's cache of the compiled loops is) and ``core.interrupts`` (Ctrl+C held back
while numba loads them) only; never planning.
"""
