"""OpenCV camera calibration files (``cv2.FileStorage`` YAML/XML) → pinhole intrinsics."""

from __future__ import annotations

import math
import re
from pathlib import Path

import yaml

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


class _Bad(ValueError):
    """A calibration file that does not read; the message completes "calibration file 'X' ..."."""


def _matrix(value, key):
    """A {rows, cols, data} opencv-matrix as a list of rows of floats."""
    if not isinstance(value, dict):
        raise _Bad(f"has no {key} matrix (an opencv-matrix with rows, cols and data)")
    rows, cols, data = value.get("rows"), value.get("cols"), value.get("data")
    for what, n in (("rows", rows), ("cols", cols)):
        if isinstance(n, bool) or not isinstance(n, int) or not 0 < n <= MAX_DIM:
            raise _Bad(f"has a {key} whose {what} is not a whole number from 1 to {MAX_DIM}")
    if not isinstance(data, list) or len(data) != rows * cols:
        raise _Bad(f"has a {key} whose data does not have rows × cols = {rows * cols} values")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data):
        raise _Bad(f"has a {key} whose data is not all numbers")
    return [[float(v) for v in data[r * cols:(r + 1) * cols]] for r in range(rows)]


def _number(text):
    try:
        v = float(text)
    except ValueError:
        return text
    return int(text) if re.fullmatch(r"[-+]?\d+", text.strip()) else v


def _from_xml(text: str) -> dict:
    """OpenCV's XML FileStorage: <opencv_storage> with scalars and opencv-matrix nodes."""
    import xml.etree.ElementTree as ET

    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise _Bad("declares a DOCTYPE or entities, which OpenCV never writes")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise _Bad(f"is not valid XML ({' '.join(str(exc).split())})") from None
    if root.tag != "opencv_storage":
        raise _Bad("is XML but not an OpenCV FileStorage file (no <opencv_storage>)")
    out = {}
    for node in root:
        if node.get("type_id") == "opencv-matrix":
            m = {child.tag: (child.text or "").strip() for child in node}
            out[node.tag] = {"rows": _number(m.get("rows", "")), "cols": _number(m.get("cols", "")),
                             "data": [_number(v) for v in m.get("data", "").split()]}
        elif len(node) == 0:
            out[node.tag] = _number((node.text or "").strip())
        else:
            out[node.tag] = {child.tag: child.text for child in node}
    return out


def _from_yaml(text: str) -> dict:
    """OpenCV's YAML FileStorage: a ``%YAML:1.0`` header (which YAML 1.1 readers refuse),
    then a mapping whose matrices carry the ``!!opencv-matrix`` tag. No aliases."""
    from . import yamlnodes

    body = re.sub(r"\A\s*%YAML:?[ \t]*1\.[0-9][^\n]*\n", "", text, count=1)
    root, problems = yamlnodes.compose(body)
    if root is None:
        raise _Bad(problems[0].message if problems else "is empty")
    seen = set()

    def walk(node, depth):
        if depth > MAX_DEPTH:
            raise _Bad(f"is nested more than {MAX_DEPTH} levels deep")
        if id(node) in seen:
            raise _Bad("uses YAML aliases, which OpenCV never writes")
        seen.add(id(node))
        tag = node.tag
        if isinstance(node, yaml.MappingNode):
            if tag not in (yamlnodes.MAP, "tag:yaml.org,2002:opencv-matrix", "tag:yaml.org,2002:opencv-nd-matrix"):
                raise _Bad(f"holds an unexpected YAML tag '{tag}'")
            return {str(k.value): walk(v, depth + 1) for k, v in node.value}
        if isinstance(node, yaml.SequenceNode):
            if tag != yamlnodes.SEQ:
                raise _Bad(f"holds an unexpected YAML tag '{tag}'")
            return [walk(v, depth + 1) for v in node.value]
        data, problems = yamlnodes.plain_data(node)
        if problems:
            raise _Bad(f"holds an unreadable value ({problems[0].message})")
        return data

    data = walk(root, 0)
    if not isinstance(data, dict):
        raise _Bad("is not a mapping of names to values")
    return data


def _from_json(text: str) -> dict:
    import json

    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise _Bad(f"is not valid JSON ({' '.join(str(exc).split())[:120]})") from None
    if not isinstance(data, dict):
        raise _Bad("is not a JSON object of names to values")
    return data


def read_calibration(path) -> Camera:
    """Read camera_matrix, image_width and image_height of an OpenCV FileStorage file (YAML,
    XML or JSON, as ``cv2.FileStorage`` writes them); distortion is ignored (SPEC §1).

    The file is parsed here, not by OpenCV: OpenCV raises ``cv2.error``/``SystemError`` or
    even aborts the process on some malformed files, and allocates whatever sizes a file
    claims. Raises ValueError with a one-line message for a missing, empty, binary,
    oversized or unreadable file, a camera_matrix that is not a finite 3×3 matrix with
    positive focal lengths, an image size that is not two positive whole numbers."""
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
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{name} is not a text file (OpenCV FileStorage YAML or XML)") from None
    if "\x00" in text:
        raise ValueError(f"{name} is not a text file (it contains NUL bytes)")
    trouble = _text_problem(text)
    if trouble:
        raise ValueError(f"{name} {trouble}")
    start = text.lstrip()
    try:
        if start.startswith("<"):
            data = _from_xml(text)
        elif start.startswith("{"):
            data = _from_json(text)
        else:
            data = _from_yaml(text)
        k = _matrix(data.get("camera_matrix"), "camera_matrix")
        if len(k) != 3 or len(k[0]) != 3:
            raise _Bad("has no 3×3 camera_matrix")
        size = []
        for key in ("image_width", "image_height"):
            value = data.get(key)
            if value is None:
                raise _Bad("lacks image_width or image_height")
            if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= 1_000_000:
                raise _Bad(f"has an {key} that is not a positive whole number of pixels ({value!r})")
            size.append(value)
    except _Bad as exc:
        raise ValueError(f"{name} {exc}") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"{name} cannot be read (nested too deeply)") from None
    fx, fy, cx, cy = k[0][0], k[1][1], k[0][2], k[1][2]
    if not all(math.isfinite(v) for row in k for v in row) or not (fx > 0 and fy > 0):
        raise ValueError(f"{name} has an invalid camera_matrix (focal lengths must be finite and > 0)")
    return Camera(fx=fx, fy=fy, cx=cx, cy=cy, width=size[0], height=size[1], calibration=str(path))


def write_calibration(path, camera: Camera, distortion=None) -> None:
    """Write intrinsics as OpenCV's calibration tools do (for examples and tests)."""
    import cv2
    import numpy as np

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("image_width", int(camera.width))
        fs.write("image_height", int(camera.height))
        fs.write("camera_matrix", camera.matrix())
        fs.write("distortion_coefficients", np.zeros((5, 1)) if distortion is None else np.asarray(distortion, float))
    finally:
        fs.release()
