"""Files: open, save, reopen; problems on open; unsaved-changes questions; autosave and
recovery after a crash; recent files and the window layout in QSettings; dropped files."""

import shutil

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QCloseEvent, QDragEnterEvent, QDropEvent

from disasm_gui.app.main import offer_recovery, open_window
from disasm_gui.app.recovery import RecoveryStore
from disasm_gui.core.product.paths import default_product, products_dir
from disasm_gui.core.product.productfile import product_to_dict
from disasm_gui.core.loading import load_product


def copy_of(tmp_path, name="minimal.yaml"):
    dst = tmp_path / name
    shutil.copy(products_dir() / name, dst)
    shutil.copytree(products_dir() / "meshes", tmp_path / "meshes", dirs_exist_ok=True)  # what shapes need
    return dst


def test_open_edit_save_reopen(make_window, tmp_path):
    path = copy_of(tmp_path)
    w = make_window(path)
    assert not w.isWindowModified() and "minimal.yaml" in w.windowTitle()
    f = w.matrix_models["F"]
    f.toggle(f.index(1, 0))  # board fastened by s1
    w.tree_model.setData(w.tree_model.index_for_id("cover"), "lid")
    c = w.matrix_models["C_fasteners"]
    c.setData(c.index(0, 1), "0.5")  # s1 with the gripper
    assert w.isWindowModified()
    edited = product_to_dict(w.document.product)
    matrices = w.document.matrices()
    assert w.save()
    assert not w.isWindowModified() and not w.document.modified
    again = load_product(path)
    assert product_to_dict(again) == edited
    assert again.fastener("s1").fastens == ["lid", "chassis", "board"]
    assert again.fastener("s1").costs == {"screwdriver": 2.0, "gripper": 0.5}
    w2 = make_window(path)
    m2 = w2.document.matrices()
    for name in ("U_closure", "U_contact", "F", "A", "C_fasteners"):
        np.testing.assert_array_equal(getattr(m2, name), getattr(matrices, name))
    # undo after a save makes the document modified again, redo makes it clean
    w.act_undo.trigger()
    assert w.isWindowModified()
    w.act_redo.trigger()
    assert not w.isWindowModified()


def test_save_as_and_recent_files(make_window, tmp_path, prompter, settings):
    w = make_window(products_dir() / "minimal.yaml")
    out = tmp_path / "box.yaml"
    prompter.save_answer = str(out)
    w.tree_model.setData(w.tree_model.index_for_id(None), "Box")
    assert w.save_as()
    assert load_product(out).name == "Box"
    assert w.document.path == str(out) and "box.yaml" in w.windowTitle()
    assert w.recent_files()[0] == str(out)
    assert str(products_dir() / "minimal.yaml") in w.recent_files()
    w._fill_recent_menu()
    assert [a.text() for a in w.recent_menu.actions()][:2] == ["box.yaml", "minimal.yaml"]


def test_save_as_elsewhere_keeps_the_meshes_and_says_so(make_window, tmp_path, prompter):
    """Save As into another folder rewrites the relative mesh name to find the same file
    (core: tests/test_save_as_paths.py); the status bar says so and the inspector shows the
    new file."""
    (tmp_path / "a").mkdir()
    path = copy_of(tmp_path / "a", "desktop_pc.yaml")
    w = make_window(path)
    w.inspector.show_item(None)
    assert str(path) in w.inspector.summary.text()
    out = tmp_path / "b" / "pc.yaml"
    out.parent.mkdir()
    prompter.save_answer = str(out)
    assert w.save_as()
    assert w.document.product.component("chassis").shape.mesh == "../a/meshes/desktop_pc_chassis.stl"
    message = w.statusBar().currentMessage()
    assert "1 file name(s) rewritten" in message and "../a/meshes/desktop_pc_chassis.stl" in message
    assert str(out) in w.inspector.summary.text() and str(path) not in w.inspector.summary.text()
    assert load_product(out).component("chassis").shape.mesh == "../a/meshes/desktop_pc_chassis.stl"


def test_new_document_is_untitled_and_save_asks_for_a_path(make_window, tmp_path, prompter):
    w = make_window(products_dir() / "minimal.yaml")
    w.act_new.trigger()
    assert w.document.path is None and w.document.product.components == []
    assert w.tree_model.rowCount(w.tree_model.index_for_id(None)) == 0
    assert w.matrix_models["U"].rowCount() == 0
    w.add_item("component")
    prompter.save_answer = None  # the user cancels the file dialog
    assert not w.save() and w.document.modified
    prompter.save_answer = str(tmp_path / "new.yaml")
    assert w.save() and load_product(tmp_path / "new.yaml").component_ids() == ["component1"]


def test_file_with_problems_lists_each_with_its_location(make_window, tmp_path, prompter):
    """It opens (to be fixed in the app): each problem is in the Problems panel with its
    line; no dialog. (More in test_problems.py.)"""
    w = make_window(products_dir() / "minimal.yaml")
    bad = tmp_path / "bad.yaml"
    text = (products_dir() / "minimal.yaml").read_text()
    text = text.replace("fastens: [cover, chassis]", "fastens: [cover, nothing]")
    text = text.replace("{gripper: 0.5}", "{gripper: -0.5}")
    bad.write_text(text)
    assert w.open_path(bad)
    assert not prompter.problem_reports and w.document.path == str(bad)
    problems = w.problems_panel.model.problems()
    assert len(problems) == 2
    lines = text.splitlines()
    for p in problems:
        assert p.file == str(bad) and p.line is not None and p.path
    by_path = {p.path: p for p in problems}
    assert "nothing" in lines[by_path["fasteners[0].fastens[1]"].line - 1]
    assert "-0.5" in lines[by_path["unions[1].costs.gripper"].line - 1]


def test_unsaved_changes_are_asked_about(make_window, tmp_path, prompter):
    path = copy_of(tmp_path)
    w = make_window(path)
    w.tree_model.setData(w.tree_model.index_for_id("cover", 1), "Lid")
    # opening another file: cancel keeps everything
    prompter.unsaved_answers = ["cancel"]
    assert not w.open_path(products_dir() / "desktop_pc.yaml")
    assert prompter.asked_unsaved == 1 and w.document.path == str(path)
    # closing: cancel refuses the close
    prompter.unsaved_answers = ["cancel"]
    ev = QCloseEvent()
    w.closeEvent(ev)
    assert not ev.isAccepted() and prompter.asked_unsaved == 2
    # closing: save writes the file first
    prompter.unsaved_answers = ["save"]
    ev = QCloseEvent()
    w.closeEvent(ev)
    assert ev.isAccepted() and load_product(path).component("cover").name == "Lid"


def test_autosave_and_recovery_after_a_crash(make_window, tmp_path, prompter, qtbot, orphan):
    path = copy_of(tmp_path)
    store = RecoveryStore(tmp_path / "recovery")
    w = make_window(path, recovery=store, autosave_ms=20)
    assert not w.autosave_timer.isActive()
    w.tree_model.setData(w.tree_model.index_for_id("board", 1), "Main board")
    assert w.autosave_timer.isActive()
    qtbot.waitUntil(lambda: bool(list(store.directory.glob("*.yaml"))), timeout=3000)
    edited = product_to_dict(w.document.product)
    assert store.pending() == []  # this process is alive: not a crash
    orphan(store)  # pretend the process died
    [rec] = store.pending()
    assert rec.original == str(path)
    w.autosave_timer.stop()
    w2 = make_window(None, recovery=store)
    assert offer_recovery(w2, store)
    assert prompter.asked_recover == [rec]
    assert product_to_dict(w2.document.product) == edited
    assert w2.document.path == str(path) and w2.isWindowModified()
    assert load_product(path).component("board").name == "Board"  # the file itself untouched
    # saving the recovered document removes its autosave
    assert w2.save()
    assert list(store.directory.glob("*")) == []


def test_discarding_a_recovery_deletes_it(make_window, tmp_path, prompter, orphan):
    store = RecoveryStore(tmp_path / "rec")
    product = load_product(products_dir() / "minimal.yaml")
    store.write(product, None)
    orphan(store)
    prompter.recover_answer = "discard"
    w = make_window(None, recovery=None)
    assert not offer_recovery(w, store)
    assert list(store.directory.iterdir()) == []


def test_normal_close_leaves_no_autosave(make_window, tmp_path):
    path = copy_of(tmp_path)
    store = RecoveryStore(tmp_path / "recovery")
    w = make_window(path, recovery=store)
    w.tree_model.setData(w.tree_model.index_for_id("board", 1), "B")
    assert w.autosave() is not None and list(store.directory.glob("*.yaml"))
    w.close()  # the scripted prompter discards
    assert list(store.directory.glob("*")) == []


def test_window_layout_and_settings_persist(make_window, settings):
    w = make_window(products_dir() / "minimal.yaml")
    w.inspector_dock.hide()
    w.close()
    assert settings.value("windowState") is not None and settings.value("geometry") is not None
    w2 = make_window(products_dir() / "minimal.yaml")
    assert w2.inspector_dock.isHidden()
    assert w2.recent_files()[0].endswith("minimal.yaml")


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # QDragEnterEvent takes a QPoint
def test_dropping_a_product_file_opens_it(make_window, tmp_path):
    path = copy_of(tmp_path, "gear_pump.yaml")
    w = make_window(products_dir() / "minimal.yaml")
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    enter = QDragEnterEvent(w.rect().center(), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    w.dragEnterEvent(enter)
    assert enter.isAccepted()
    w.dropEvent(QDropEvent(QPointF(w.rect().center()), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier))
    assert w.document.path == str(path)
    other = QMimeData()
    other.setUrls([QUrl.fromLocalFile(str(tmp_path / "notes.txt"))])
    enter = QDragEnterEvent(w.rect().center(), Qt.CopyAction, other, Qt.LeftButton, Qt.NoModifier)
    enter.accept()
    w.dragEnterEvent(enter)
    assert not enter.isAccepted()


def test_no_argument_opens_the_desktop_pc(qtbot, prompter):
    w = open_window(None, prompter=prompter)
    qtbot.addWidget(w)
    assert w.document.path == str(default_product())
    assert w.document.product.name == "Desktop PC"
