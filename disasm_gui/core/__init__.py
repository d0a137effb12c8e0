"""The headless core of disasm-gui. Never imports Qt (tests/test_core_headless.py proves it).

Subjects, one package each; imports run one way (tests/test_architecture.py enforces it):

- ``product/``: the product model, its file, validation, hierarchy, matrices, edit commands.
  Imports nothing else of the core.
- ``planning/``: the SPEC §2 rules, the optimal and the paper's planner, plans. Imports
  ``product`` only; servo costs reach it as data, the cost table.
- ``servo/``: camera, Pinocchio arm, product → servo tasks, the IBVS loop, batched costs and
  the camera image. Imports ``product`` only.

At the top, modules that compose subjects or serve all of them: ``progress`` (the state
object of long work), ``loading`` (product file + the arm check), ``document`` (the open
document: product, undo stack, servo costs), ``interrupts`` (Ctrl+C held back while numba
loads a kernel).
"""
