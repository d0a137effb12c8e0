"""OpenCV camera calibration files (``cv2.FileStorage`` YAML/XML) → pinhole intrinsics."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np

from . import files
from .model import Camera


MAX_CALIBRATION_BYTES = 1024 * 1024  # OpenCV's files for one camera are a few kB
MAX_DEPTH = 16  # a calibration file is a flat map of a few values and matrices
MAX_DIM = 64  # rows/cols of any matrix in it (camera_matrix is 3x3, distortion 1x14 at most)

_DIMS = re.compile(r"\b(rows|cols)\b\s*(?::|>)\s*\"?(\d+)")
_XML_TAG = re.compile(r"<(/?)([A-Za-z_][^\s>/]*)[^>]*?(/?)>")


def _text_problem(text: str):
    """Why OpenCV must not be given this text (too deep, huge dimensions), or None.

    OpenCV allocates what ``rows`` x ``cols`` say before it reads the data and recurses on
    nesting, so these are checked on the text first."""
    for m in _DIMS.finditer(text):
        if int(m.group(2)) > MAX_DIM:
            return f"declares a matrix with {m.group(1)} {m.group(2)} (at most {MAX_DIM})"
    depth = deepest = 0
    if text.lstrip().startswith("<"):
        for m in _XML_TAG.finditer(text):
            if m.group(2).startswith(("?", "!")) or m.group(3):
                continue
            depth += -1 if m.group(1) else 1
            deepest = max(deepest, depth)
    else:
        for ch in text:
            if ch in "[{":
                depth += 1
                deepest = max(deepest, depth)
            elif ch in "]}":
                depth -= 1
        for line in text.splitlines():
            body = line.lstrip(" ")
            if body and not body.startswith("#"):
                deepest = max(deepest, (len(line) - len(body)) // 2)
    if deepest > MAX_DEPTH:
        return f"is nested {deepest} levels deep (at most {MAX_DEPTH})"
    return None


def read_calibration(path) -> Camera:
    """Read camera_matrix, image_width and image_height; distortion is read and ignored.

    Raises ValueError with a plain one-line message for anything else: a missing, empty,
    binary, oversized or unreadable file, a camera_matrix that is not a finite 3×3 matrix
    with positive focal lengths, an image size that is not two positive whole numbers.
    OpenCV's own exceptions (``cv2.error``, ``SystemError``) never get out."""
    path = Path(path)
    name = f"calibration file '{path}'"
    if not path.exists():
        raise ValueError(f"{name} does not exist")
    try:
        raw = files.read_bytes(path, MAX_CALIBRATION_BYTES, "calibration file")
    except files.InputFileError as exc:
        raise ValueError(f"{name}: {exc}") from None
    if not raw.strip():
        raise ValueError(f"{name} is empty")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{name} is not a text file (OpenCV FileStorage YAML or XML)") from None
    if "\x00" in text:
        raise ValueError(f"{name} is not a text file (it contains NUL bytes)")
    trouble = _text_problem(text)
    if trouble:
        raise ValueError(f"{name} {trouble}")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except Exception as exc:  # cv2.error, or SystemError for text it cannot parse
        raise ValueError(f"{name} is not an OpenCV FileStorage file ({_first_line(exc)})") from None
    try:
        if not fs.isOpened():
            raise ValueError(f"{name} cannot be opened as an OpenCV FileStorage file")
        try:
            k_node = fs.getNode("camera_matrix")
            k = None if k_node.empty() or not k_node.isMap() else k_node.mat()
            w = fs.getNode("image_width")
            h = fs.getNode("image_height")
            fs.getNode("distortion_coefficients")  # read and ignored (SPEC §1)
        except Exception as exc:
            raise ValueError(f"{name} has an unreadable camera_matrix ({_first_line(exc)})") from None
        if k is None or np.shape(k) != (3, 3):
            raise ValueError(f"{name} has no 3×3 camera_matrix")
        if w.empty() or h.empty():
            raise ValueError(f"{name} lacks image_width or image_height")
        size = []
        for key, node in (("image_width", w), ("image_height", h)):
            value = node.real() if (node.isInt() or node.isReal()) else None
            if value is None or not math.isfinite(value) or value != int(value) or not 0 < value <= 1e6:
                raise ValueError(f"{name}: {key} must be a positive whole number of pixels")
            size.append(int(value))
        width, height = size
    finally:
        fs.release()
    k = np.asarray(k, dtype=float)
    if not np.all(np.isfinite(k)) or not (k[0, 0] > 0 and k[1, 1] > 0):
        raise ValueError(f"{name} has an invalid camera_matrix (focal lengths must be finite and > 0)")
    return Camera(fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]), cy=float(k[1, 2]),
                  width=width, height=height, calibration=str(path))


def _first_line(exc) -> str:
    """OpenCV's reason in a few words: the cv2.error behind a SystemError, without the
    source file and line OpenCV puts first."""
    cause = exc.__cause__ or exc.__context__
    if isinstance(exc, SystemError) and cause is not None:
        exc = cause
    if isinstance(exc, SystemError):
        return "OpenCV cannot parse it"
    text = " ".join(str(exc).split())
    if "nelems" in text:
        return "its data does not have rows × cols values"
    text = re.sub(r"^OpenCV\([^)]*\)\s*\S+:\d+:\s*error:\s*\([^)]*\)\s*", "", text)
    return text[:160] if text else type(exc).__name__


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
