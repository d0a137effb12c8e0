"""Save As into another folder keeps the product's file names working (URDF, calibration,
meshes): they are rewritten to name the same files from the new folder, and only those."""

import os
import shutil
from pathlib import Path

import pytest

from disasm_gui.core.document import Document
from disasm_gui.core.loading import load_product
from disasm_gui.core.product.paths import products_dir, relocate, robots_dir
from disasm_gui.core.servo import offenders as geo


def project(tmp_path: Path) -> Path:
    """The bundled desktop PC (a relative mesh) with a URDF path and a calibration file."""
    src = tmp_path / "work"
    shutil.copytree(products_dir() / "meshes", src / "meshes")
    (src / "robots").mkdir()
    shutil.copy(robots_dir() / "ur5.urdf", src / "robots" / "arm.urdf")
    (src / "cam.yaml").write_text(
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        "   data: [ 800., 0., 320., 0., 800., 240., 0., 0., 1. ]\n")
    text = (products_dir() / "desktop_pc.yaml").read_text()
    camera = "camera: {fx: 800, fy: 800, cx: 320, cy: 240, width: 640, height: 480}"
    assert "{urdf: ur5," in text and camera in text
    text = text.replace("{urdf: ur5,", "{urdf: robots/arm.urdf,", 1).replace(camera, "camera: {calibration: cam.yaml}")
    path = src / "pc.yaml"
    path.write_text(text)
    return path


def mesh_names(product) -> list:
    return [c.shape.mesh for c in product.components if c.shape is not None and c.shape.kind == "mesh"]


def test_save_as_elsewhere_rewrites_relative_names_to_the_same_files(tmp_path):
    path = project(tmp_path)
    doc = Document.open(path)
    assert doc.product.camera.calibration == "cam.yaml"
    assert mesh_names(doc.product) == ["meshes/desktop_pc_chassis.stl"]
    other = tmp_path / "elsewhere" / "deeper"
    other.mkdir(parents=True)
    doc.save(other / "copy.yaml")
    want = {
        "robot.urdf": "../../work/robots/arm.urdf",
        "camera.calibration": "../../work/cam.yaml",
    }
    got = {where: new for where, _old, new in doc.relocated}
    mesh_where = [w for w in got if w.endswith(".shape.mesh")]
    assert len(mesh_where) == 1 and got.pop(mesh_where[0]) == "../../work/meshes/desktop_pc_chassis.stl"
    assert got == want
    # the saved file loads from its new folder with the same meshes and arm
    again = load_product(other / "copy.yaml")
    assert again.robot.urdf == "../../work/robots/arm.urdf"
    assert (other / again.robot.urdf).resolve() == (path.parent / "robots" / "arm.urdf").resolve()
    assert len(geo.product_obstacles(again)) == len(geo.product_obstacles(load_product(path)))
    # only those lines changed: the rest of the file (comments included) is as it was
    before = path.read_text().splitlines()
    after = (other / "copy.yaml").read_text().splitlines()
    assert len(before) == len(after)
    differ = [b for a, b in zip(before, after) if a != b]
    assert len(differ) == 3
    assert sum("../../work/robots/arm.urdf" in b for b in differ) == 1
    assert sum("../../work/cam.yaml" in b for b in differ) == 1
    assert sum("../../work/meshes/desktop_pc_chassis.stl" in b for b in differ) == 1


def test_names_that_find_a_file_in_the_new_folder_and_bundled_names_stay(tmp_path):
    path = project(tmp_path)
    doc = Document.open(path)
    copy = tmp_path / "copy"
    shutil.copytree(path.parent / "meshes", copy / "meshes")  # the meshes came along
    doc.save(copy / "pc.yaml")
    assert [w for w, _o, _n in doc.relocated if w.endswith(".shape.mesh")] == []
    assert mesh_names(doc.product) == ["meshes/desktop_pc_chassis.stl"]
    assert doc.product.robot.urdf == "../work/robots/arm.urdf"
    # a bundled robot name is not a file name
    product = load_product(products_dir() / "minimal.yaml")
    product.robot.urdf = "ur5"
    assert relocate(product, products_dir(), tmp_path) == []
    assert product.robot.urdf == "ur5"


def test_saving_in_the_same_folder_rewrites_nothing(tmp_path):
    path = project(tmp_path)
    doc = Document.open(path)
    doc.save(path.parent / "renamed.yaml")
    assert doc.relocated == []
    assert doc.product.robot.urdf == "robots/arm.urdf"


def test_a_failed_save_leaves_the_names_as_they_were(tmp_path, monkeypatch):
    path = project(tmp_path)
    doc = Document.open(path)
    other = tmp_path / "other"
    other.mkdir()
    import disasm_gui.core.document as document

    def broken(product, target):
        raise OSError("disk full")

    monkeypatch.setattr(document, "save_product", broken)
    with pytest.raises(OSError):
        doc.save(other / "x.yaml")
    assert doc.product.robot.urdf == "robots/arm.urdf"
    assert mesh_names(doc.product) == ["meshes/desktop_pc_chassis.stl"]
    assert doc.path == str(path)


@pytest.mark.skipif(os.name != "posix", reason="symlinked folders")
def test_absolute_names_are_left_alone(tmp_path):
    path = project(tmp_path)
    doc = Document.open(path)
    absolute = str((path.parent / "robots" / "arm.urdf").resolve())
    doc.product.robot.urdf = absolute
    other = tmp_path / "other"
    other.mkdir()
    doc.save(other / "x.yaml")
    assert doc.product.robot.urdf == absolute
    assert "robot.urdf" not in [w for w, _o, _n in doc.relocated]


def test_a_bare_urdf_name_that_is_no_bundled_robot_is_a_file_name(tmp_path):
    """A URDF name without '/' or '.urdf' is a bundled robot only when there is one by that
    name (as loading reads it); otherwise it names a file and moves like the others."""
    path = project(tmp_path)
    shutil.copy(path.parent / "robots" / "arm.urdf", path.parent / "myarm")
    doc = Document.open(path)
    doc.product.robot.urdf = "myarm"
    other = tmp_path / "other"
    other.mkdir()
    doc.save(other / "x.yaml")
    assert doc.product.robot.urdf == "../work/myarm"
