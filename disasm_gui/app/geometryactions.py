"""The geometry commands of the main window (SPEC §6): Edit › Infer unions from shapes, and
File › Import assembly / Import folder of parts. Both call the same core functions as
``disasm infer`` and ``disasm import``; the suggestions are shown, with what differs from
the product, before they are added as one undoable edit."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QApplication, QDialog, QDialogButtonBox, QFileDialog, QLabel, QPlainTextEdit, QVBoxLayout,
)

from ..core.geometry import importing, inference
from ..core.product.commands import AddInferred
from .actions import make_action

ASSEMBLY_FILTER = ("Assemblies (*.glb *.gltf *.3mf *.obj *.stl *.ply *.off *.step *.stp);;"
                   "glTF (*.glb *.gltf);;3MF (*.3mf);;OBJ (*.obj);;STEP (*.step *.stp);;All files (*)")


class InferenceDialog(QDialog):
    """The suggestions and the differences from the product; OK adds the suggestions."""

    def __init__(self, summary, details, can_add, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Unions inferred from the shapes")
        lay = QVBoxLayout(self)
        head = QLabel(summary)
        head.setWordWrap(True)
        lay.addWidget(head)
        self.text = QPlainTextEdit(details)
        self.text.setReadOnly(True)
        self.text.setLineWrapMode(QPlainTextEdit.NoWrap)
        lay.addWidget(self.text)
        buttons = QDialogButtonBox(QDialogButtonBox.Ok | QDialogButtonBox.Cancel if can_add else QDialogButtonBox.Close)
        if can_add:
            buttons.button(QDialogButtonBox.Ok).setText("Add the suggestions")
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)
        self.resize(760, 520)


def review_inference(window, summary, details, can_add) -> bool:
    """The real dialog (``Prompter.review_inference`` calls this)."""
    return InferenceDialog(summary, details, can_add, window).exec() == QDialog.Accepted and can_add


def open_assembly(window, start, folder=False):
    if folder:
        return QFileDialog.getExistingDirectory(window, "Import a folder of parts (one mesh file each)", start) or None
    path, _ = QFileDialog.getOpenFileName(window, "Import assembly", start, ASSEMBLY_FILTER)
    return path or None


def install_geometry_actions(w) -> None:
    w.act_infer = make_action(w, "&Infer unions from shapes…", lambda: infer_unions(w), "Ctrl+I",
                              "Suggest contacts, closures and fastened parts from the shapes (SPEC §6)")
    w.act_import = make_action(w, "&Import assembly…", lambda: import_assembly(w, folder=False), "Ctrl+Shift+I",
                               "A new product from a glTF/GLB, 3MF, OBJ, STL/PLY or STEP assembly")
    w.act_import_folder = make_action(w, "Import &folder of parts…", lambda: import_assembly(w, folder=True), None,
                                      "A new product from a folder holding one mesh file per part")


class _Busy:
    def __enter__(self):
        QApplication.setOverrideCursor(Qt.WaitCursor)

    def __exit__(self, *exc):
        QApplication.restoreOverrideCursor()


def inference_texts(product, result):
    """(summary, details, number of suggestions) for the review dialog."""
    diff = inference.differences(product, result)
    n_new = len(diff["new_unions"]) + sum(len(v) for v in diff["new_fastens"].values())
    summary = (f"{len(result.components)} components with shapes: {len(result.contacts)} contacts, "
               f"{len(result.closures)} closures. ")
    if n_new:
        summary += (f"{len(diff['new_unions'])} unions and {sum(len(v) for v in diff['new_fastens'].values())} "
                    f"fastened components are not in the product yet; adding them keeps everything it has "
                    f"(new unions get no costs until you give them).")
    else:
        summary += "The product already has every union and fastened component the shapes show."
    if result.overlaps:
        summary += f" {len(result.overlaps)} pairs of components overlap at rest: the model is wrong there."
    return summary, inference.report_text(product, result), n_new


def _infer(product, base_dir, state=None):
    return inference.infer(product, base_dir=base_dir, state=state)


def infer_unions(w) -> None:
    """Edit › Infer unions from shapes: runs in the background (status bar progress), then
    shows the suggestions; what the user accepts is one undoable edit."""
    product = w.editor.product
    if not any(c.shape is not None and c.pose is not None for c in product.components):
        w.prompter.warn("Infer unions", "No component has both a shape and a pose: give shapes in the inspector first.")
        return
    base = str(Path(product.source).parent) if product.source else None
    snapshot = product.copy()
    task = w.worker.start("infer", _infer, snapshot, base)
    w.act_infer.setEnabled(False)
    task.progress.connect(lambda f, m: w.statusBar().showMessage(f"Inferring unions: {m}"))
    task.finished.connect(lambda result: _review(w, snapshot, result))
    task.failed.connect(lambda exc: w.prompter.warn("Infer unions", f"The shapes cannot be used: {exc}"))
    task.ended.connect(lambda: w.act_infer.setEnabled(True))


def _review(w, snapshot, result) -> bool:
    w.statusBar().clearMessage()
    summary, details, n_new = inference_texts(snapshot, result)
    if not w.prompter.review_inference(summary, details, n_new > 0):
        return False
    diff = inference.differences(snapshot, result)
    unions = [(u.between, u.kind, u.route) for u in diff["new_unions"]]
    ok = w.editor.push(AddInferred(unions, diff["new_fastens"], "Add unions inferred from the shapes"))
    if ok:
        w.statusBar().showMessage(f"Added {len(unions)} unions without costs: give them costs before planning", 8000)
    return ok


def import_assembly(w, folder=False) -> bool:
    """File › Import: a new product from an assembly, saved beside its meshes and opened."""
    if not w.maybe_save():
        return False
    start = str(Path(w.document.path).parent) if w.document.path else str(Path.cwd())
    src = w.prompter.open_assembly(start, folder)
    if not src:
        return False
    out = w.prompter.save_file(str(Path(src).with_suffix(".yaml")) if not folder else str(Path(src) / "product.yaml"))
    if not out:
        return False
    try:
        with _Busy():
            product, result = importing.import_assembly(src, out)
            from ..core.product.productfile import save_product

            save_product(product, out)
    except importing.AssemblyError as exc:
        w.prompter.warn("Import", str(exc))
        return False
    except Exception as exc:  # a product that cannot be written: ProductError lists why
        problems = getattr(exc, "problems", None)
        if problems is None:
            raise
        w.prompter.problems("Import", f"Could not write {out}:", problems)
        return False
    if not w.open_path(out, ask=False):
        return False
    w.statusBar().showMessage(
        f"Imported {len(product.components)} components and {len(product.fasteners)} fasteners with "
        f"{len(product.unions)} inferred unions: add tools and give costs, then plan", 10000)
    return True
