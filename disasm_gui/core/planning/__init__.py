"""Planning: the SPEC §2 rules, the optimal (A*) and the paper's planner, plans and states.

Imports ``core.product`` and ``core.progress`` only. Servo costs come in as a table
(``(item, tool) -> cost``) computed by ``core.servo.costs``; planning never imports the servo.
"""
