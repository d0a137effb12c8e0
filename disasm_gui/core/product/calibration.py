"""OpenCV camera calibration files (``cv2.FileStorage`` YAML/XML) → pinhole intrinsics."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from .model import Camera


def read_calibration(path) -> Camera:
    """Read camera_matrix, image_width and image_height; distortion is read and ignored.

    Raises ValueError with a plain message when the file is missing or incomplete.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"calibration file '{path}' does not exist")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise ValueError(f"calibration file '{path}' is not an OpenCV FileStorage file ({exc.msg.strip()})") from None
    try:
        if not fs.isOpened():
            raise ValueError(f"calibration file '{path}' cannot be opened as an OpenCV FileStorage file")
        k = fs.getNode("camera_matrix").mat()
        w = fs.getNode("image_width")
        h = fs.getNode("image_height")
        fs.getNode("distortion_coefficients")  # read and ignored (SPEC §1)
        if k is None or np.shape(k) != (3, 3):
            raise ValueError(f"calibration file '{path}' has no 3×3 camera_matrix")
        if w.empty() or h.empty():
            raise ValueError(f"calibration file '{path}' lacks image_width or image_height")
        width, height = int(w.real()), int(h.real())
    finally:
        fs.release()
    k = np.asarray(k, dtype=float)
    if not np.all(np.isfinite(k)) or width <= 0 or height <= 0 or not (k[0, 0] > 0 and k[1, 1] > 0):
        raise ValueError(f"calibration file '{path}' has an invalid camera_matrix or image size")
    if not all(math.isfinite(v) for v in (k[0, 2], k[1, 2])):
        raise ValueError(f"calibration file '{path}' has a non-finite principal point")
    return Camera(fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]), cy=float(k[1, 2]),
                  width=width, height=height, calibration=str(path))


def write_calibration(path, camera: Camera, distortion=None) -> None:
    """Write intrinsics as OpenCV's calibration tools do (for examples and tests)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("image_width", int(camera.width))
        fs.write("image_height", int(camera.height))
        fs.write("camera_matrix", camera.matrix())
        fs.write("distortion_coefficients", np.zeros((5, 1)) if distortion is None else np.asarray(distortion, float))
    finally:
        fs.release()
