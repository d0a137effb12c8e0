"""Live validation and in-place matrix updates against a full recompute.

A Document keeps its problems (validation.LiveValidation: only the sections an edit
touched are checked again) and its matrices (matrices.update_matrices: only the cells an
edit touched are filled again) up to date after every edit, undo and redo. On random edit
sequences — valid products and products with problems, accepted and refused edits, undo
and redo — both must equal, exactly, what validate_product and compute_matrices give for
the product as it is, and the cells a Change names must cover every cell that changed.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from disasm_gui.core import document as document_module
from disasm_gui.core.document import Document
from disasm_gui.core.product import commands as cmd
from disasm_gui.core.product.commands import CommandRefused, cell_command
from disasm_gui.core.product.generate import generate_product, random_servo_table
from disasm_gui.core.product.matrices import compute_matrices
from disasm_gui.core.product.model import CLOSURE, CONTACT, Component, Pose, Union
from disasm_gui.core.product.validation import validate_product

MATRICES = ("U_closure", "U_contact", "F", "A", "A_fasteners", "A_assemblies", "C", "C_fasteners")
COST_VALUES = ("0", "", "1.5", "2", 0, 3.25, "-1", "abc", "1e400")


def with_problems(product, rng):
    """The product with a few problems of the kinds an opened file may hold."""
    comps = product.component_ids()
    a, b, c = rng.sample(comps, 3)
    product.unions.append(Union((a, a), CONTACT))  # a union on one component
    product.unions.append(Union((a, "ghost"), CONTACT))  # an unknown component
    product.unions.append(Union((b, c), CLOSURE))  # a closure cycle b -> c -> b
    product.unions.append(Union((c, b), CLOSURE))
    product.unions.append(Union((b, c), CLOSURE, {"nosuchtool": 1.0}))  # a repeat, unknown tool
    product.tools[0].standoff = -1.0
    for x in product.components[:3]:  # poses and costs an edit can mend
        x.pose = Pose((float("nan"), 0.0, 0.0), (0.0, 0.0, 0.0))
    for u in [u for u in product.unions if u.kind == CONTACT][:3]:
        u.costs = dict(u.costs, **{product.tools[-1].id: -2.0})
    product.components.append(Component(id="bad id"))
    if product.fasteners:
        product.fasteners[0].fastens = product.fasteners[0].fastens + ["ghost"]
    return product


def random_command(product, rng):
    kind = rng.random()
    comps = product.component_ids()
    if kind < 0.55 and comps:
        name = rng.choice(MATRICES)
        rk, ck = cmd.MATRIX_SHAPES[name]
        rows, cols = cmd.matrix_labels(product, rk), cmd.matrix_labels(product, ck)
        if not rows or not cols:
            return None
        r, c = rng.randrange(len(rows)), rng.randrange(len(cols))
        if name == "C":
            # mostly cells that hold a union, so costs really change
            joined = [u for u in product.unions if len(u.between) == 2 and all(x in comps for x in u.between)]
            mendable = [u for u in joined if any(v == -2.0 for v in u.costs.values())]
            if joined and rng.random() < 0.8:
                u = rng.choice(mendable if mendable and rng.random() < 0.4 else joined)
                r, c = comps.index(u.between[0]), comps.index(u.between[1])
        value = rng.choice(COST_VALUES) if name in ("C", "C_fasteners") else rng.choice((0, 1, "1", "2"))
        tool = rng.choice(product.tool_ids()) if product.tools else None
        return cell_command(product, name, r, c, value, tool)
    if kind < 0.62:
        closures = [u for u in product.unions if u.kind == CLOSURE and len(u.between) == 2]
        if closures:
            u = rng.choice(closures)
            return cmd.SetUnionRoute(u.between[0], u.between[1], rng.choice((None, "r1", "r2")))
    if kind < 0.68:
        items = comps + product.fastener_ids() + product.subassembly_ids()
        subs = product.subassembly_ids()
        if items:
            return cmd.MoveItem(rng.choice(items), rng.choice(subs + [None]) if subs else None)
    if kind < 0.74 and comps:
        target = rng.choice(comps[:3] if rng.random() < 0.5 else comps)  # the first three may have bad poses
        return cmd.SetPose(target, Pose((rng.random(), 0.0, rng.choice((0.1, float("nan")))), (0, 0, 0)))
    if kind < 0.78 and product.tools:
        return cmd.SetToolField(rng.choice(product.tool_ids()), rng.choice(cmd.TOOL_FIELDS), rng.choice((0.0, 0.2, -1)))
    if kind < 0.81:
        return cmd.SetSetting("camera", "fx", rng.choice((500.0, -3.0)))
    if kind < 0.84 and comps:
        return cmd.SetName(rng.choice(comps), f"name {rng.random():.3f}")
    if kind < 0.88 and comps:
        return cmd.RenameId(rng.choice(comps), rng.choice(("renamed", "x" + str(rng.randrange(99)), "bad id")))
    if kind < 0.92:
        return cmd.new_item(product, rng.choice(("component", "fastener", "tool")))
    if kind < 0.96:
        ids = product.all_ids()
        return cmd.DeleteItems([rng.choice(ids)]) if ids else None
    ids = comps + product.subassembly_ids()
    return cmd.DuplicateItem(rng.choice(ids)) if ids else None


def check_against_full(doc, seen_cells, before):
    p = doc.product
    assert doc.stack.problems() == validate_product(p, base_dir=None)
    full = compute_matrices(p, doc.servo_table)
    live = doc.matrices()
    for name in ("components", "fasteners", "subassemblies", "tools"):
        assert getattr(live, name) == getattr(full, name)
    for name in ("U_closure", "U_contact", "U", "F", "A", "A_fasteners", "A_assemblies", "C_fasteners",
                 "C_fasteners_base"):
        np.testing.assert_array_equal(getattr(live, name), getattr(full, name), err_msg=name)
    for t in full.tools:
        np.testing.assert_array_equal(live.C[t], full.C[t], err_msg=f"C:{t}")
        np.testing.assert_array_equal(live.C_base[t], full.C_base[t], err_msg=f"C_base:{t}")
    if seen_cells is not None and before is not None:
        # every cell that changed lies in a rectangle the Change named
        for name, old in before.items():
            new = full.C if name == "C" else getattr(full, name)
            pairs = [(old[t], new[t]) for t in full.tools] if name == "C" else [(old, new)]
            covered = np.zeros(pairs[0][1].shape, dtype=bool)
            for r0, c0, r1, c1 in seen_cells.get(name, ()):
                covered[r0:r1 + 1, c0:c1 + 1] = True
            for o, n in pairs:
                assert not ((o != n) & ~covered).any(), name


def snapshot(doc):
    mx = doc.matrices()
    out = {n: getattr(mx, n).copy() for n in ("U_closure", "U_contact", "U", "F", "A", "A_fasteners",
                                                "A_assemblies", "C_fasteners")}
    out["C"] = {t: a.copy() for t, a in mx.C.items()}
    return out


@pytest.mark.parametrize("seed,broken", [(0, False), (1, False), (2, True), (3, True), (4, False), (5, True)])
def test_random_edits_match_full_recompute(seed, broken):
    rng = random.Random(seed)
    product = generate_product(24 + 6 * seed, seed)
    if broken:
        product = with_problems(product, rng)
    doc = Document(product)
    doc.set_servo_table(random_servo_table(product, seed))
    changes = []
    doc.add_listener(changes.append)
    incremental = 0
    for _step in range(160):
        before = snapshot(doc)
        changes.clear()
        roll = rng.random()
        try:
            if roll < 0.12:
                doc.undo()
            elif roll < 0.2:
                doc.redo()
            else:
                command = random_command(doc.product, rng)
                if command is None:
                    continue
                doc.push(command)
        except CommandRefused:
            pass
        edits = [c for c in changes if c.kind == "edit"]
        cells = edits[-1].cells if edits else None
        incremental += cells is not None
        check_against_full(doc, cells, before if cells is not None else None)
    assert incremental > 40  # the in-place path was really taken, not only full recomputes


def test_live_validation_checks_only_what_an_edit_touched(monkeypatch):
    """A cost cell edit re-checks the unions of that edit alone (counted), yet the problem
    it brings is found: a union-cost problem appears and goes with undo."""
    product = with_problems(generate_product(40, 7), random.Random(7))
    doc = Document(product)
    u = next(u for u in product.unions if u.kind == CONTACT and u.between[0] != u.between[1]
             and all(x in product.component_ids() for x in u.between))
    from disasm_gui.core.product import validation

    calls = []
    original = validation.validate_parts

    def counting(*args, **kwargs):
        calls.append(sorted(kwargs.get("keep") or {}))
        return original(*args, **kwargs)

    monkeypatch.setattr(validation, "validate_parts", counting)
    tool = product.tool_ids()[1]
    doc.push(cmd.SetUnionCost(u.between[0], u.between[1], CONTACT, tool, 4.0))
    assert calls == [["fasteners", "hierarchy", "ids", "poses", "settings", "shapes", "tools"]]  # all but unions
    assert doc.stack.problems() == validate_product(product)
    # the union now has a cost with a tool the next edit renames away: an "all" edit
    doc.push(cmd.RenameId(tool, "other_tool"))
    assert calls[-1] == []
    assert doc.stack.problems() == validate_product(product)
    doc.undo()
    doc.undo()
    assert doc.stack.problems() == validate_product(product)


def test_matrices_follow_in_place_and_say_which_cells(monkeypatch):
    product = generate_product(30, 3)
    doc = Document(product)
    mx = doc.matrices()
    computed = []
    monkeypatch.setattr(document_module, "compute_matrices",
                        lambda *a, **k: computed.append(1) or compute_matrices(*a, **k))
    seen = []
    doc.add_listener(seen.append)
    comps = product.component_ids()
    pair = next((a, b) for a in comps for b in comps
                if a != b and not any(set(u.between) == {a, b} for u in product.unions))
    doc.push(cmd.SetUnion(pair[0], pair[1], CONTACT, True))
    j, k = comps.index(pair[0]), comps.index(pair[1])
    assert doc.matrices() is mx and not computed
    assert mx.U_contact[j, k] == mx.U_contact[k, j] == mx.U[j, k] == 1
    assert sorted(seen[0].cells["U_contact"]) == sorted([(j, k, j, k), (k, j, k, j)])
    assert "F" not in seen[0].cells and "A" not in seen[0].cells
    doc.undo()
    assert mx.U_contact[j, k] == mx.U[j, k] == 0 and not computed
    doc.push(cmd.new_item(product, "component"))  # a new row: computed again
    doc.matrices()
    assert computed == [1]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_new_servo_costs_follow_in_place(seed):
    """A new servo table changes the C cells of the items whose costs changed: filled in
    place, exactly as compute_matrices, and the Change names them."""
    rng = random.Random(seed)
    product = generate_product(40, seed)
    if seed == 2:
        product = with_problems(product, rng)
    doc = Document(product)
    table = random_servo_table(product, seed)
    doc.set_servo_table(table)
    doc.matrices()
    seen = []
    doc.add_listener(seen.append)
    keys = sorted(table)
    partial = 0
    for _round in range(12):
        before = snapshot(doc)
        table = dict(table)
        for k in rng.sample(keys, rng.randint(1, 4)):
            table[k] = rng.choice((float("inf"), 0.0, rng.uniform(0.1, 3.0)))
        mx = doc.matrices()
        doc.set_servo_table(table)
        cells = seen[-1].cells
        partial += cells is not None and doc.matrices() is mx
        check_against_full(doc, cells, before if cells is not None else None)
    assert partial == 12
