"""Planning: the SPEC §2 rules, the optimal (A*) and the paper's planner, plans and states.

Imports ``core.product``, ``core.progress``, ``core.numbacache`` (where numba's cache
of the compiled bounds is) and ``core.interrupts`` (Ctrl+C held back while numba loads
them) only. Servo costs come in as a table
(``(item, tool) -> cost``) computed by ``core.servo.costs``; planning never imports the servo.
"""
