"""The app's geometry: shapes in the inspector, Edit › Infer unions, File › Import (SPEC §6)."""

import shutil

from PySide6.QtCore import Qt

from disasm_gui.core.product.model import Shape
from disasm_gui.core.product.paths import products_dir


def test_shape_edits_are_undoable_commands(minimal_window):
    w = minimal_window
    w.select("board")
    box = w.inspector.shape_box
    assert box.isVisible() and box.kind.currentData() == "none"
    box.kind.setCurrentIndex(box.kind.findData("box"))
    for spin, v in zip(box.box_size, (0.1, 0.08, 0.004)):
        spin.setValue(v)
    box.shape_apply.click()
    assert w.document.product.component("board").shape == Shape("box", (0.1, 0.08, 0.004))
    box.kind.setCurrentIndex(box.kind.findData("cylinder"))
    box.cyl_radius.setValue(0.02)
    box.cyl_length.setValue(0.01)
    box.shape_apply.click()
    assert w.document.product.component("board").shape == Shape("cylinder", radius=0.02, length=0.01)
    w.editor.undo_stack.undo()
    assert w.document.product.component("board").shape.kind == "box"
    assert box.kind.currentData() == "box"  # the panel follows the undo
    w.editor.undo_stack.undo()
    assert w.document.product.component("board").shape is None


def test_bad_shapes_and_directions_are_refused(minimal_window, prompter):
    w = minimal_window
    w.select("board")
    box = w.inspector.shape_box
    box.kind.setCurrentIndex(box.kind.findData("sphere"))
    box.sphere_radius.setValue(0.0)
    box.shape_apply.click()
    assert w.document.product.component("board").shape is None and "> 0" in prompter.warnings[-1]
    box.kind.setCurrentIndex(box.kind.findData("mesh"))
    box.mesh_path.setText("meshes/none.stl")
    box.shape_apply.click()  # a missing mesh file would add a problem: refused
    assert w.document.product.component("board").shape is None
    box.default_extract.setChecked(False)
    assert w.document.product.component("board").extract == {"z": (0.0, 0.0, 1.0)}
    box.extract_edit.setPlainText("up: 0, 0, 1\nside: 0 0 0")
    box.extract_apply.click()
    assert "zero vector" in prompter.warnings[-1]
    box.extract_edit.setPlainText("up: 0, 0, 1\nside: [1, 0, 0]")
    box.extract_apply.click()
    assert w.document.product.component("board").extract == {"up": (0.0, 0.0, 1.0), "side": (1.0, 0.0, 0.0)}


def test_a_fastener_has_a_shape_but_no_directions(window):
    window.select("side_screw1")
    box = window.inspector.shape_box
    assert box.kind.currentData() == "cylinder" and not box.extract_edit.isVisibleTo(window.inspector)


def pump_without_unions(tmp_path):
    shutil.copytree(products_dir() / "meshes", tmp_path / "meshes")
    text = (products_dir() / "gear_pump.yaml").read_text()
    head, _, _ = text.partition("unions:")
    path = tmp_path / "pump.yaml"
    path.write_text(head + "servo: {weight: 0.05}\n")
    return path


def test_infer_shows_the_suggestions_then_adds_them_as_one_edit(make_window, tmp_path, prompter):
    w = make_window(pump_without_unions(tmp_path))
    assert w.document.product.unions == []
    w.act_infer.trigger()
    assert w.worker.wait(60)
    summary, details, can_add = prompter.reviews[-1]
    assert can_add and "18 unions" in summary and "new: cover → o_ring" in details
    p = w.document.product
    assert len(p.unions) == 18 and all(not u.costs for u in p.unions)
    w.select("cover")
    header = [w.inspector.costs.headerData(r, Qt.Vertical) for r in range(w.inspector.costs.rowCount())]
    assert header and all("no costs" in h for h in header)
    w.editor.undo_stack.undo()  # one step
    assert w.document.product.unions == []
    prompter.review_answer = False
    w.act_infer.trigger()
    assert w.worker.wait(60)
    assert w.document.product.unions == [] and len(prompter.reviews) == 2  # declined: nothing added


def test_infer_on_a_product_that_has_everything(window, prompter):
    window.act_infer.trigger()
    assert window.worker.wait(60)
    summary, _, can_add = prompter.reviews[-1]
    assert not can_add and "already has every union" in summary


def test_infer_without_shapes_says_so(minimal_window, prompter):
    minimal_window.act_infer.trigger()
    assert "No component has both a shape and a pose" in prompter.warnings[-1] and prompter.reviews == []


def test_import_an_assembly_opens_the_new_product(make_window, tmp_path, prompter):
    w = make_window(products_dir() / "minimal.yaml")
    prompter.assembly_answer = str(products_dir() / "assemblies" / "gear_pump.glb")
    prompter.save_answer = str(tmp_path / "imported.yaml")
    w.act_import.trigger()
    assert w.document.path == str(tmp_path / "imported.yaml")
    p = w.document.product
    assert len(p.components) == 11 and len(p.fasteners) == 4 and len(p.unions) == 18
    assert (tmp_path / "meshes" / "cover.stl").is_file()
    assert "give costs" in w.statusBar().currentMessage()


def test_import_of_a_bad_file_warns(make_window, tmp_path, prompter):
    w = make_window(products_dir() / "minimal.yaml")
    (tmp_path / "bad.glb").write_bytes(b"nonsense")
    prompter.assembly_answer = str(tmp_path / "bad.glb")
    prompter.save_answer = str(tmp_path / "bad.yaml")
    w.act_import.trigger()
    assert "cannot read" in prompter.warnings[-1] and w.document.product.name == "Minimal box"


def test_infer_of_a_bad_mesh_warns(make_window, tmp_path, prompter):
    path = pump_without_unions(tmp_path)
    w = make_window(path)
    (tmp_path / "meshes" / "gear_pump_body.stl").write_bytes(b"solid broken\n")  # broken after opening
    from disasm_gui.core.geometry import meshes
    meshes.clear_cache()
    w.act_infer.trigger()
    assert w.worker.wait(60)
    assert "cannot be used" in prompter.warnings[-1] and prompter.reviews == []
    assert w.act_infer.isEnabled()
