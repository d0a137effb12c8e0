"""The pinhole camera: intrinsics (from the product or an OpenCV calibration file) and projection.

Pixels follow OpenCV: u = fx·x + cx, v = fy·y + cy with x = X/Z, y = Y/Z the normalized
coordinates of a point (X, Y, Z) in the camera frame (z forward, x right, y down).
A calibration file is what OpenCV's calibration tools write with ``cv::FileStorage``
(YAML or XML): ``camera_matrix`` (3×3), ``image_width``, ``image_height`` and usually
``distortion_coefficients``, which is read and ignored (SPEC §1); the product loader reads
it (``calibration.read_calibration``) into the Camera's fx, fy, cx, cy, width, height,
which is all the servo uses.
"""

from __future__ import annotations

import math

import numpy as np

from ..product.calibration import read_calibration, write_calibration  # noqa: F401  (one reader, shared)
from ..product.model import Camera


def load_camera(path) -> Camera:
    """Intrinsics from an OpenCV calibration file (see ``calibration.read_calibration``).

    Raises ValueError with a plain message naming the file when it cannot be used.
    """
    return read_calibration(path)


def check_camera(camera: Camera) -> list:
    """Problems with the intrinsics (empty when usable)."""
    out = []
    for name in ("fx", "fy", "cx", "cy"):
        value = getattr(camera, name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            out.append(f"camera.{name} must be a finite number")
    if not out and (camera.fx <= 0 or camera.fy <= 0):
        out.append("camera.fx and camera.fy must be > 0")
    for name in ("width", "height"):
        value = getattr(camera, name)
        if not isinstance(value, (int, np.integer)) or value <= 0:
            out.append(f"camera.{name} must be a positive integer")
    return out


def to_camera_frame(wMc: np.ndarray, points_w: np.ndarray) -> np.ndarray:
    """Points (…, N, 3) in the world frame expressed in the camera frame of pose(s) wMc (…, 4, 4)."""
    R = wMc[..., :3, :3]
    t = wMc[..., :3, 3]
    return np.matmul(points_w - t[..., None, :], R)


def normalized(points_c: np.ndarray) -> np.ndarray:
    """Normalized image coordinates (…, N, 2) of camera-frame points (…, N, 3)."""
    return points_c[..., :2] / points_c[..., 2:3]


def to_pixels(camera: Camera, xy: np.ndarray) -> np.ndarray:
    """Pixels (…, 2) of normalized coordinates (…, 2)."""
    return xy * (camera.fx, camera.fy) + (camera.cx, camera.cy)


def to_normalized(camera: Camera, uv: np.ndarray) -> np.ndarray:
    """Normalized coordinates (…, 2) of pixels (…, 2)."""
    return (np.asarray(uv, dtype=float) - (camera.cx, camera.cy)) / (camera.fx, camera.fy)


def project(camera: Camera, wMc: np.ndarray, points_w: np.ndarray) -> np.ndarray:
    """Pixels (…, N, 2) of world points seen from camera pose(s) wMc (no distortion)."""
    return to_pixels(camera, normalized(to_camera_frame(wMc, points_w)))


def in_image(camera: Camera, uv: np.ndarray) -> np.ndarray:
    """True where a pixel lies in the image: 0 <= u < width and 0 <= v < height."""
    u = uv[..., 0]
    v = uv[..., 1]
    return (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
