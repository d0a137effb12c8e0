"""The product: model, file (YAML), validation, hierarchy, matrices, edit commands.

Owns everything that is a fact of the product file. Imports no other subject of the core
(not planning, not servo) and no Qt.
"""
