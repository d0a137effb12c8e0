"""Exports from the app: the plan JSON (SPEC §5), plots as PNG, a servo playback as a video.

- ``export_plan(plan, path)``: ``core.planning.plan.plan_to_json``, validated against
  ``resources/schemas/plan.schema.json`` before anything is written; a plan that does not
  match is refused with each problem's place (``steps[3].tool: ...``). The file is
  written atomically (a temporary file renamed over the target).
- ``export_png(item, path, width)``: a pyqtgraph PlotItem, or a whole GraphicsScene, through
  ``pyqtgraph.exporters.ImageExporter``.
- ``export_video(product, traj, path, ...)``: ``core.servo.render.trajectory_video`` (OpenCV);
  takes ``state`` so the app runs it in the background.

Every failure is an ``ExportError`` whose message says what and where; no traceback.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

from ..core.product.paths import schemas_dir
from ..core.planning.plan import plan_to_json

PLAN_SCHEMA = "plan.schema.json"


class ExportError(Exception):
    """An export that could not be done; the message is for the user."""


# --- plan JSON ----------------------------------------------------------------------------------
def load_schema(name: str = PLAN_SCHEMA) -> dict:
    path = schemas_dir() / name
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError as exc:
        raise ExportError(f"cannot read the schema {path}: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise ExportError(f"{path}:{exc.lineno}: the schema is not valid JSON: {exc.msg}") from None


def _where(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(the document)"


def schema_problems(doc: dict, schema: dict) -> list:
    """Every way doc breaks schema, as 'place: message' lines (empty when it matches)."""
    import jsonschema

    cls = jsonschema.validators.validator_for(schema)
    try:
        cls.check_schema(schema)
    except jsonschema.SchemaError as exc:
        raise ExportError(f"the schema itself is invalid: {exc.message}") from None
    validator = cls(schema)
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(map(str, e.absolute_path)))
    return [f"{_where(e.absolute_path)}: {e.message}" for e in errors]


def _finite(value, where="") -> None:
    """JSON has no inf or NaN: refuse them with their place."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ExportError(f"{where or '(the document)'}: {value} is not a finite number, JSON cannot hold it")
    if isinstance(value, dict):
        for k, v in value.items():
            _finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _finite(v, f"{where}[{i}]")


def plan_document(plan) -> dict:
    """The plan's JSON document, checked against the plan schema (raises ExportError)."""
    doc = plan_to_json(plan)
    _finite(doc)
    problems = schema_problems(doc, load_schema(PLAN_SCHEMA))
    if problems:
        raise ExportError(f"the plan does not match {PLAN_SCHEMA}:\n" + "\n".join(problems))
    return doc


def write_text_atomic(text: str, path) -> None:
    path = Path(path)
    directory = path.resolve().parent
    if not directory.is_dir():
        raise ExportError(f"cannot write {path}: the folder {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}-", suffix=".tmp")
    except OSError as exc:
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None


def export_plan(plan, path) -> dict:
    """Write the plan JSON (SPEC §5) to path after validating it; returns the document."""
    doc = plan_document(plan)
    write_text_atomic(json.dumps(doc, indent=2, allow_nan=False) + "\n", path)
    return doc


def export_trajectory(traj, cost, path, offences=()) -> dict:
    """Write a servo trajectory as its disasm-servo/1 JSON (SPEC §5) with its SPEC §7
    offenders: the document ``disasm servo --json`` writes (core costs.one_to_json), written
    as the CLI writes it; returns the document."""
    from ..core.servo.costs import one_to_json

    doc = one_to_json(traj, cost, list(offences))
    write_text_atomic(json.dumps(doc, indent=2, allow_nan=False) + "\n", path)
    return doc


# --- images -----------------------------------------------------------------------------------
def export_png(item, path, width: int | None = None) -> str:
    """A PlotItem (or a GraphicsScene) as a PNG of ``width`` pixels (default: its size on screen)."""
    import pyqtgraph.exporters as pgx

    path = str(path)
    if not Path(path).resolve().parent.is_dir():
        raise ExportError(f"cannot write {path}: its folder does not exist")
    try:
        exporter = pgx.ImageExporter(item)
        if width:
            exporter.parameters()["width"] = int(width)
        exporter.export(path)
    except Exception as exc:  # pyqtgraph raises plain Exception for a zero-sized item
        raise ExportError(f"cannot export {path}: {exc}") from None
    if not os.path.isfile(path) or os.path.getsize(path) == 0:
        raise ExportError(f"cannot export {path}: nothing was written (is the format supported?)")
    return path


# --- video ------------------------------------------------------------------------------------
def export_video(product, traj, path, fps: float = 25.0, stride: int = 1, state=None, side=None) -> int:
    """Render the trajectory's playback to a video file with OpenCV; returns frames written.

    ``side(k)``: a BGR image put beside the camera image of sample k (the 3D view); it draws
    with OpenGL, so a call with ``side`` runs in the GUI thread."""
    from ..core.servo.render import trajectory_video

    if traj.samples == 0:
        raise ExportError(f"{traj.item} / {traj.tool}: the trajectory has no samples to play")
    if not Path(path).resolve().parent.is_dir():
        raise ExportError(f"cannot write {path}: its folder does not exist")
    try:
        count = trajectory_video(product, traj, path, fps=fps, stride=stride, state=state, side=side)
    except ValueError as exc:
        raise ExportError(str(exc)) from None
    if state is not None and state.cancelled:
        return count
    if count == 0 or not os.path.isfile(path):
        raise ExportError(f"cannot write the video {path}: no frame was written")
    return count
