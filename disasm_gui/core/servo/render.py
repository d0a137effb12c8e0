"""The simulated camera image, drawn with OpenCV, and video export of a servo playback.

``render_frame`` draws what the eye-in-hand camera would see at one sample: the work table
(a grid on the world plane z = 0), every item of the product that has a pose (its feature
outline), and, on top, the servoed item's current features, their traces so far and the
desired features. Images are BGR ``uint8`` arrays of the camera's size, y down.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .camera import to_camera_frame
from ..product.model import Camera, Product

# BGR colours
BACKGROUND_TOP = (58, 52, 46)
BACKGROUND_BOTTOM = (92, 84, 74)
GRID = (120, 112, 100)
ITEM = (128, 124, 116)
TARGET = (60, 200, 255)
DESIRED = (80, 220, 80)
TRACE = (255, 160, 60)
FEATURE_COLOURS = ((60, 60, 255), (255, 120, 40), (40, 200, 255), (200, 80, 220), (80, 200, 80), (220, 220, 60))


@dataclass(frozen=True)
class SceneItem:
    id: str
    kind: str
    points_w: np.ndarray  # (N, 3) feature points in the world frame


def scene_items(product: Product) -> list:
    """Every component, fastener and subassembly with a pose, as world-frame feature points."""
    out = []
    for kind, group in (("component", product.components), ("fastener", product.fasteners),
                        ("subassembly", product.subassemblies)):
        for item in group:
            if item.pose is None:
                continue
            wMx = item.pose.matrix()
            pts = item.feature_points()
            out.append(SceneItem(item.id, kind, pts @ wMx[:3, :3].T + wMx[:3, 3]))
    return out


def _table_grid(extent=0.6, step=0.05, centre=(0.5, 0.1)):
    """Line segments (M, 2, 3) of a grid on the world plane z = 0 around ``centre``."""
    xs = np.arange(-extent, extent + 1e-9, step)
    cx, cy = centre
    segs = [((cx + x, cy - extent, 0.0), (cx + x, cy + extent, 0.0)) for x in xs]
    segs += [((cx - extent, cy + y, 0.0), (cx + extent, cy + y, 0.0)) for y in xs]
    return np.array(segs, dtype=float)


def _project(camera: Camera, wMc: np.ndarray, points_w: np.ndarray):
    """(pixels (N, 2), in front (N,)) of world points through OpenCV's pinhole model."""
    front = to_camera_frame(wMc, points_w)[:, 2] > 1e-6
    cMw = np.linalg.inv(wMc)
    rvec, _ = cv2.Rodrigues(cMw[:3, :3])
    px, _ = cv2.projectPoints(points_w.reshape(-1, 1, 3), rvec, cMw[:3, 3], camera.matrix(), None)
    return px.reshape(-1, 2), front


def _background(camera: Camera) -> np.ndarray:
    h, w = int(camera.height), int(camera.width)
    ramp = np.linspace(0.0, 1.0, h)[:, None, None]
    top = np.array(BACKGROUND_TOP, float)
    bottom = np.array(BACKGROUND_BOTTOM, float)
    img = (top + (bottom - top) * ramp).astype(np.uint8)
    return np.ascontiguousarray(np.broadcast_to(img, (h, w, 3)))


def _pt(p):
    return int(round(float(p[0]) * 16)), int(round(float(p[1]) * 16))  # 4 bits of sub-pixel precision


def render_frame(camera: Camera, wMc, scene=(), target=None, features_px=None, desired_px=None,
                 trace_px=None, label=None) -> np.ndarray:
    """The simulated camera image at camera pose ``wMc`` (4×4), BGR uint8 (height × width × 3)."""
    img = _background(camera)
    shift = 4
    if wMc is not None:
        wMc = np.asarray(wMc, float)
        grid = _table_grid()
        px, front = _project(camera, wMc, grid.reshape(-1, 3))
        px, front = px.reshape(-1, 2, 2), front.reshape(-1, 2)
        for seg, ok in zip(px, front):
            if ok.all():
                cv2.line(img, _pt(seg[0]), _pt(seg[1]), GRID, 1, cv2.LINE_AA, shift)
        for item in scene:
            px, front = _project(camera, wMc, item.points_w)
            if not front.all() or len(px) == 0:
                continue
            colour = TARGET if item.id == target else ITEM
            poly = np.array([_pt(p) for p in px], np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [poly], True, colour, 2 if item.id == target else 1, cv2.LINE_AA, shift)
            if item.id != target:
                anchor = px.mean(axis=0)
                if 0 <= anchor[0] < camera.width and 0 <= anchor[1] < camera.height:
                    cv2.putText(img, item.id, (int(anchor[0]) + 4, int(anchor[1]) - 4),
                                cv2.FONT_HERSHEY_SIMPLEX, 0.33, colour, 1, cv2.LINE_AA)
    if trace_px is not None and len(trace_px) > 1:
        tr = np.asarray(trace_px, float)
        for j in range(tr.shape[1]):
            poly = (tr[:, j, :] * 16).round().astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [poly], False, TRACE, 1, cv2.LINE_AA, shift)
    if desired_px is not None:
        for p in np.asarray(desired_px, float):
            cv2.drawMarker(img, (int(round(p[0])), int(round(p[1]))), DESIRED, cv2.MARKER_CROSS, 14, 2, cv2.LINE_AA)
    if features_px is not None:
        for j, p in enumerate(np.asarray(features_px, float)):
            cv2.circle(img, _pt(p), 5 * 16, FEATURE_COLOURS[j % len(FEATURE_COLOURS)], -1, cv2.LINE_AA, shift)
    if label:
        cv2.putText(img, label, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (240, 240, 240), 1, cv2.LINE_AA)
    return img


def trajectory_frame(product: Product, traj, k: int, scene=None, camera=None) -> np.ndarray:
    """The camera image at sample k of a servo trajectory (see servo.Trajectory)."""
    camera = camera or product.camera
    scene = scene_items(product) if scene is None else scene
    n = traj.features_px.shape[0]
    if n == 0:
        return render_frame(camera, None, label=f"{traj.item} / {traj.tool}: no samples")
    k = int(np.clip(k, 0, n - 1))
    wMc = traj.camera_poses[k] if len(traj.camera_poses) > k else None
    label = f"{traj.item} / {traj.tool}  sample {k}/{n - 1}"
    if k == n - 1 and traj.failure:
        label += f"  FAILED: {traj.failure}"
    return render_frame(camera, wMc, scene, traj.item, traj.features_px[k], traj.desired_px,
                        traj.features_px[: k + 1], label)


def write_video(frames, path, fps: float = 25.0) -> int:
    """Write BGR frames to a video file (mp4v for .mp4, MJPG otherwise). Returns frames written.

    Raises ValueError when OpenCV cannot open a writer for that path.
    """
    path = Path(path)
    writer = None
    count = 0
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2]
                fourcc = cv2.VideoWriter_fourcc(*("mp4v" if path.suffix.lower() == ".mp4" else "MJPG"))
                writer = cv2.VideoWriter(str(path), fourcc, float(fps), (w, h))
                if not writer.isOpened():
                    raise ValueError(f"OpenCV cannot write a video to '{path}' (try .avi or .mp4)")
            writer.write(np.ascontiguousarray(frame))
            count += 1
    finally:
        if writer is not None:
            writer.release()
    return count


def beside(frame: np.ndarray, side: np.ndarray) -> np.ndarray:
    """``side`` (BGR) to the right of ``frame``, scaled to its height."""
    h = frame.shape[0]
    if side.shape[0] != h:
        w = max(1, int(round(side.shape[1] * h / side.shape[0])))
        side = cv2.resize(side, (w, h), interpolation=cv2.INTER_AREA)
    return np.hstack([frame, np.ascontiguousarray(side[:, :, :3])])


def trajectory_video(product: Product, traj, path, fps: float = 25.0, stride: int = 1, state=None,
                     side=None) -> int:
    """Render every ``stride``-th sample of a trajectory to a video file. Returns frames written.

    ``side``: a function of the sample index giving a BGR image put to the right of the
    camera image (the app's 3D view), or None."""
    scene = scene_items(product)
    n = traj.features_px.shape[0]
    indices = list(range(0, n, max(1, int(stride))))
    if indices and indices[-1] != n - 1:
        indices.append(n - 1)

    def frames():
        for i, k in enumerate(indices):
            if state is not None:
                if state.cancelled:
                    return
                state.progress(i / max(1, len(indices)), f"frame {i + 1}/{len(indices)}")
            frame = trajectory_frame(product, traj, k, scene)
            yield frame if side is None else beside(frame, side(k))

    return write_video(frames(), path, fps)
