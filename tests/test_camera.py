"""The pinhole camera: projection against OpenCV, image bounds, calibration files."""

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from disasm_gui.core.servo import camera as cam
from disasm_gui.core.product.model import Camera
from disasm_gui.core.loading import product_from_text

ROOT = Path(__file__).resolve().parents[1]


def _rigid(rng):
    rvec = rng.normal(size=3) * 0.7
    R, _ = cv2.Rodrigues(rvec)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = rng.normal(size=3) * 0.2
    return T


def test_projection_matches_cv2_project_points():
    rng = np.random.default_rng(3)
    camera = Camera(fx=812.5, fy=790.25, cx=331.0, cy=228.5, width=640, height=480)
    for _ in range(20):
        wMc = _rigid(rng)
        # points in front of the camera, expressed in the world
        pc = np.column_stack([rng.uniform(-0.2, 0.2, 9), rng.uniform(-0.2, 0.2, 9), rng.uniform(0.2, 1.5, 9)])
        pw = pc @ wMc[:3, :3].T + wMc[:3, 3]
        cMw = np.linalg.inv(wMc)
        rvec, _ = cv2.Rodrigues(cMw[:3, :3])
        ref, _ = cv2.projectPoints(pw, rvec, cMw[:3, 3], camera.matrix(), np.zeros(5))
        ours = cam.project(camera, wMc, pw)
        np.testing.assert_allclose(ours, ref.reshape(-1, 2), rtol=0, atol=1e-9)


def test_batched_projection_equals_one_by_one():
    rng = np.random.default_rng(4)
    camera = Camera()
    poses = np.stack([_rigid(rng) for _ in range(5)])
    pts = rng.normal(size=(5, 4, 3)) + (0, 0, 3)
    batched = cam.project(camera, poses, pts)
    for i in range(5):
        np.testing.assert_array_equal(batched[i], cam.project(camera, poses[i], pts[i]))


def test_normalized_and_pixels_round_trip():
    camera = Camera(fx=700.0, fy=650.0, cx=300.0, cy=250.0)
    uv = np.array([[0.0, 0.0], [639.5, 479.5], [300.0, 250.0]])
    xy = cam.to_normalized(camera, uv)
    np.testing.assert_allclose(xy[2], (0.0, 0.0))
    np.testing.assert_allclose(xy[0], (-300 / 700, -250 / 650))
    np.testing.assert_allclose(cam.to_pixels(camera, xy), uv)


def test_in_image_bounds_are_half_open():
    camera = Camera(width=640, height=480)
    uv = np.array([[0.0, 0.0], [639.999, 479.999], [640.0, 10.0], [10.0, 480.0], [-1e-9, 10.0], [10.0, -1e-9]])
    assert cam.in_image(camera, uv).tolist() == [True, True, False, False, False, False]


def test_check_camera_reports_bad_intrinsics():
    assert cam.check_camera(Camera()) == []
    problems = cam.check_camera(Camera(fx=-1.0, width=0, cy=math.nan))
    text = " ".join(problems)
    assert "camera.cy" in text and "camera.width" in text
    assert cam.check_camera(Camera(fx=0.0)) == ["camera.fx and camera.fy must be > 0"]


def _write_opencv_calibration(path, K, dist, size):
    """As OpenCV's calibration sample writes it (extra keys included)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("calibration_time", "Thu Jan  1 00:00:00 2026")
    fs.write("nframes", 25)
    fs.write("image_width", size[0])
    fs.write("image_height", size[1])
    fs.write("board_width", 9)
    fs.write("board_height", 6)
    fs.write("square_size", 0.025)
    fs.write("flags", 0)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", dist)
    fs.write("avg_reprojection_error", 0.21)
    fs.release()


@pytest.mark.parametrize("suffix", [".yaml", ".xml", ".json", ".yml"])
def test_reads_opencv_calibration_file(tmp_path, suffix):
    K = np.array([[905.3, 0.0, 641.7], [0.0, 903.9, 362.2], [0.0, 0.0, 1.0]])
    path = tmp_path / f"calib{suffix}"
    _write_opencv_calibration(path, K, np.array([[0.1], [-0.2], [0.001], [0.0], [0.05]]), (1280, 720))
    c = cam.load_camera(path)
    assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (905.3, 903.9, 641.7, 362.2, 1280, 720)


def test_bundled_example_calibration_loads():
    c = cam.load_camera(ROOT / "resources" / "cameras" / "example_calibration.yaml")
    assert c.width == 640 and c.height == 480
    assert c.fx > 0 and c.fy > 0 and 0 < c.cx < c.width and 0 < c.cy < c.height


def test_missing_or_broken_calibration_file_is_a_plain_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        cam.load_camera(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\nimage_width: 640\n")
    with pytest.raises(ValueError):
        cam.load_camera(bad)


def test_servo_uses_intrinsics_of_a_calibration_file(tmp_path):
    """A product with camera: {calibration: FILE}: the goal features are where those intrinsics put them."""
    from disasm_gui.core.servo import servo as sv
    from disasm_gui.core.servo import tasks as servo_tasks

    K = np.array([[760.0, 0.0, 300.0], [0.0, 770.0, 250.0], [0.0, 0.0, 1.0]])
    _write_opencv_calibration(tmp_path / "cam.yaml", K, np.zeros((5, 1)), (620, 500))
    text = (ROOT / "products" / "minimal.yaml").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("camera:"))
    text += "\ncamera: {calibration: cam.yaml}\n"
    product = product_from_text(text, source=str(tmp_path / "p.yaml"), base_dir=tmp_path)
    item = next(c for c in product.components if c.pose is not None)
    task = servo_tasks.make_task(product, item.id, product.tools[0].id)
    traj = sv.run_servo(task)
    wMx = item.pose.matrix()
    pw = item.feature_points() @ wMx[:3, :3].T + wMx[:3, 3]
    cMw = np.linalg.inv(task.goal)
    rvec, _ = cv2.Rodrigues(cMw[:3, :3])
    ref, _ = cv2.projectPoints(pw, rvec, cMw[:3, 3], K, None)
    np.testing.assert_allclose(traj.desired_px, ref.reshape(-1, 2), atol=1e-9)
