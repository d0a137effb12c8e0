"""The SPEC §2 matrices against arrays written out by hand."""

from pathlib import Path

import numpy as np

from disasm_gui.core.product.matrices import compute_matrices, matrices_to_json
from disasm_gui.core.loading import load_product, product_from_text

ROOT = Path(__file__).resolve().parents[1]


def test_minimal_matrices_by_hand():
    mx = compute_matrices(load_product(ROOT / "products" / "minimal.yaml"))
    # rows/cols: cover, board, chassis; fasteners: s1; tools: screwdriver, gripper
    assert mx.components == ["cover", "board", "chassis"]
    np.testing.assert_array_equal(mx.U_closure, [[0, 1, 0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(mx.U_contact, [[0, 0, 1], [0, 0, 1], [1, 1, 0]])
    np.testing.assert_array_equal(mx.U, [[0, 1, 1], [0, 0, 1], [1, 1, 0]])
    np.testing.assert_array_equal(mx.F, [[1], [0], [1]])
    assert mx.A.shape == (3, 0) and mx.A_fasteners.shape == (1, 0) and mx.A_assemblies.shape == (0, 0)
    np.testing.assert_array_equal(mx.C["gripper"], [[0, 0.5, 1.0], [0.5, 0, 1.5], [1.0, 1.5, 0]])
    np.testing.assert_array_equal(mx.C["screwdriver"], [[0, 0, 0], [0, 0, 4.0], [0, 4.0, 0]])
    np.testing.assert_array_equal(mx.C_fasteners, [[2.0, 0.0]])


def test_servo_costs_enter_the_mover_row_only():
    mx = compute_matrices(
        load_product(ROOT / "products" / "minimal.yaml"),
        servo_table={("cover", "gripper"): 0.25, ("s1", "screwdriver"): 0.5, ("board", "gripper"): float("inf")},
    )
    g = mx.C["gripper"]
    assert g[0, 1] == 0.75 and g[0, 2] == 1.25  # cover moves: base + 0.25
    assert g[1, 0] == 0 and g[1, 2] == 0  # board cannot move with the gripper (failed servo)
    assert g[2, 0] == 1.0  # chassis moves: no servo entry
    assert mx.C_base["gripper"][0, 1] == 0.5
    assert mx.C_fasteners[0, 0] == 2.5


HIER = """
format: disasm-product/1
tools: [{id: t}, {id: u}]
components: [{id: a}, {id: b}, {id: c}]
fasteners:
  - {id: f, fastens: [b, c], costs: {u: 2}}
  - {id: g, fastens: [a], costs: {t: 1, u: 3}}
subassemblies:
  - {id: outer, members: [a, inner, g]}
  - {id: inner, members: [b, c, f]}
unions:
  - {between: [b, c], kind: closure, route: r1, costs: {t: 1}}
  - {between: [c, a], kind: contact, costs: {u: 1}}
"""


def test_membership_matrices_by_hand():
    mx = compute_matrices(product_from_text(HIER))
    assert mx.subassemblies == ["outer", "inner"]
    np.testing.assert_array_equal(mx.A, [[1, 0], [0, 1], [0, 1]])
    np.testing.assert_array_equal(mx.A_fasteners, [[0, 1], [1, 0]])
    np.testing.assert_array_equal(mx.A_assemblies, [[0, 0], [1, 0]])
    np.testing.assert_array_equal(mx.F, [[0, 1], [1, 0], [1, 0]])
    np.testing.assert_array_equal(mx.U_closure, [[0, 0, 0], [0, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(mx.U, mx.U_closure + mx.U_contact)
    np.testing.assert_array_equal(mx.C_fasteners, [[0, 2], [1, 3]])
    doc = matrices_to_json(mx)
    assert doc["format"] == "disasm-matrices/1"
    assert doc["C"]["u"] == [[0, 0, 1], [0, 0, 0], [1, 0, 0]]
    assert doc["A_assemblies"] == [[0, 0], [1, 0]]
