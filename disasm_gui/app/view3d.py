"""The 3D view (issue 14, the paper's Figure 1): the product, the arm, the camera.

``View3D`` draws, with pyqtgraph's OpenGL view (``pyqtgraph.opengl.GLViewWidget``, through
PyOpenGL; Mesa's software GL is enough):

- the product: every component and fastener with a shape (SPEC §6) at its pose, an item
  without a shape as the polygon of its feature points; colour by kind (component blue-grey,
  fastener brass), the selected item orange, the offenders (SPEC §7) of the trajectory
  shown red while they are present, the components of unions without costs purple; the items extracted so far in the plan hidden
  or moved out along their extraction direction (``show_plan_step``/``set_plan_state``);
- a trajectory (``set_trajectory``): the arm at the current sample, translucent ghosts of
  the arm at the first (blue) and last (green) sample, the camera box (0.06 × 0.04 × 0.04 m)
  and its frustum, the lines of sight to the feature points, the camera path, the goal
  camera pose (axes and frustum);
- a floor grid of 0.1 m.

All numbers come from ``core.servo.scene`` (poses from Pinocchio); this module only draws.
The view follows ``set_sample(k)`` (the servo playback's slider and timer), orbits (left
drag), pans (middle drag or ctrl+left), zooms (wheel), fits, and has standard views (top,
front, side, iso). A click on an item selects it: ``itemPicked(id)``.

Where OpenGL is not there (Qt's offscreen platform, PyOpenGL missing, no GL context), the
panel shows a sentence saying so instead of the view, and every method is a no-op, so the
rest of the app works the same.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Optional

import numpy as np
from PySide6.QtCore import QPoint, Qt, Signal
from PySide6.QtGui import QGuiApplication, QMatrix4x4, QVector3D
from PySide6.QtWidgets import QCheckBox, QHBoxLayout, QLabel, QSlider, QToolButton, QVBoxLayout, QWidget

from ..core.servo import scene as sc
from ..core.servo.robotgeometry import RobotGeometry, robot_geometry

try:  # pyqtgraph.opengl needs PyOpenGL; without it the panel says so
    import pyqtgraph.opengl as gl

    _GL_IMPORT_ERROR = ""
except Exception as exc:  # ImportError, or PyOpenGL failing to find a GL library
    gl = None
    _GL_IMPORT_ERROR = f"{type(exc).__name__}: {exc}"

NO_GL_PLATFORMS = ("offscreen", "minimal", "minimalegl", "vnc", "linuxfb")

COMPONENT = (0.56, 0.64, 0.76, 1.0)
FASTENER = (0.85, 0.66, 0.22, 1.0)
SELECTED = (1.0, 0.45, 0.05, 1.0)
OFFENDER = (0.88, 0.12, 0.12, 1.0)
UNCOSTED = (0.62, 0.32, 0.85, 1.0)
CAMERA_BOX_COLOUR = (0.2, 0.2, 0.22, 1.0)
ARM = (0.8, 0.8, 0.82, 1.0)  # a link whose URDF gives no colour
FRUSTUM = (0.95, 0.75, 0.1, 1.0)
GOAL = (0.1, 0.65, 0.3, 1.0)
PATH = (0.0, 0.6, 0.85, 1.0)
SIGHT = (0.97, 0.85, 0.45, 1.0)
START_GHOST = (0.25, 0.45, 1.0, 0.25)
END_GHOST = (0.15, 0.75, 0.3, 0.25)
BACKGROUND = (246, 247, 250)
FEATURE_COLOURS = ((0.9, 0.1, 0.1, 1), (0.1, 0.6, 0.1, 1), (0.1, 0.3, 0.95, 1), (0.85, 0.5, 0.0, 1),
                   (0.6, 0.1, 0.7, 1), (0.0, 0.6, 0.6, 1))

STANDARD_VIEWS = {  # name -> (elevation, azimuth) in degrees (pyqtgraph's orbit camera)
    "top": (90.0, -90.0),
    "front": (0.0, -90.0),
    "side": (0.0, 0.0),
    "iso": (28.0, -55.0),
}


def gl_unavailable_reason() -> str:
    """Why the 3D view cannot draw here ('' when it can)."""
    app = QGuiApplication.instance()
    platform = app.platformName() if app is not None else ""
    if platform in NO_GL_PLATFORMS:
        return (f"The 3D view needs OpenGL, which Qt's '{platform}' platform does not provide. "
                f"Run the app in a desktop session (or under Xvfb with Mesa) to see it.")
    if gl is None:
        return f"The 3D view needs PyOpenGL, which could not be loaded ({_GL_IMPORT_ERROR})."
    from PySide6.QtGui import QOpenGLContext

    ctx = QOpenGLContext()
    if not ctx.create():
        return "The 3D view needs OpenGL, but no OpenGL context could be created on this display."
    return ""


# --- triangles of the robot's primitives (drawing only; the numbers are the URDF's) ------------
def box_triangles(size) -> tuple:
    """(V, F) of a box of edge lengths ``size`` centred on the origin."""
    h = np.asarray(size, dtype=float) / 2.0
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * h
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int64)
    return V, F


def cylinder_triangles(radius: float, length: float, sections: int = 28) -> tuple:
    """(V, F) of a closed cylinder along z, centred on the origin."""
    a = np.linspace(0.0, 2.0 * math.pi, sections, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    lo = np.column_stack([ring, np.full(sections, -length / 2.0)])
    hi = np.column_stack([ring, np.full(sections, length / 2.0)])
    V = np.vstack([lo, hi, [[0.0, 0.0, -length / 2.0]], [[0.0, 0.0, length / 2.0]]])
    i = np.arange(sections)
    j = (i + 1) % sections
    c0, c1 = 2 * sections, 2 * sections + 1
    F = np.vstack([np.column_stack([i, j, j + sections]), np.column_stack([i, j + sections, i + sections]),
                   np.column_stack([np.full(sections, c0), j, i]),
                   np.column_stack([np.full(sections, c1), i + sections, j + sections])])
    return V, F.astype(np.int64)


def sphere_triangles(radius: float) -> tuple:
    md = gl.MeshData.sphere(rows=10, cols=20, radius=radius)
    return np.asarray(md.vertexes(), dtype=float), np.asarray(md.faces(), dtype=np.int64)


def link_triangles(shape) -> tuple:
    """(V, F) of a robot LinkShape in its own frame; meshes through the §6 mesh reader."""
    if shape.kind == "box":
        return box_triangles(shape.size)
    if shape.kind == "cylinder":
        return cylinder_triangles(*shape.size)
    if shape.kind == "capsule":  # drawn as its bounding cylinder
        r, length = shape.size
        return cylinder_triangles(r, length + 2 * r)
    if shape.kind == "sphere":
        return sphere_triangles(shape.size[0])
    from ..core.geometry.meshes import read_mesh

    V, F = read_mesh(shape.mesh_path)
    return np.asarray(V, dtype=float) * np.asarray(shape.size, dtype=float), np.asarray(F, dtype=np.int64)


def _headlight_shader():
    """Flat shading lit from the viewer (both faces), instead of pyqtgraph's 'shaded', whose
    light comes from behind the scene."""
    from pyqtgraph.opengl import shaders

    name = "disasm_headlight"
    if name in shaders.ShaderProgram.names:
        return shaders.ShaderProgram.names[name]
    return shaders.ShaderProgram(name, [
        shaders.VertexShader("""
            uniform mat4 u_mvp;
            uniform mat3 u_normal;
            attribute vec4 a_position;
            attribute vec3 a_normal;
            attribute vec4 a_color;
            varying vec4 v_color;
            varying vec3 v_normal;
            void main() {
                v_normal = normalize(u_normal * a_normal);
                v_color = a_color;
                gl_Position = u_mvp * a_position;
            }
        """),
        shaders.FragmentShader("""
            #ifdef GL_ES
            precision mediump float;
            #endif
            varying vec4 v_color;
            varying vec3 v_normal;
            void main() {
                float p = abs(dot(normalize(v_normal), normalize(vec3(0.35, 0.45, 1.0))));
                gl_FragColor = vec4(v_color.rgb * (0.32 + 0.68 * p), v_color.a);
            }
        """),
    ])


def _ghost_options() -> dict:
    """Blended, depth-tested, not writing depth: a ghost never hides what lies behind it; its
    depth is pushed back a little so where it coincides with the arm (links that did not
    move) the arm's own surface wins."""
    from OpenGL import GL

    return {GL.GL_DEPTH_TEST: True, GL.GL_BLEND: True, GL.GL_CULL_FACE: False, GL.GL_POLYGON_OFFSET_FILL: True,
            "glPolygonOffset": (2.0, 8.0),
            # colour blended, the framebuffer's alpha left at 1 (Qt composes the GL widget with
            # it: a lower alpha would let the window show through)
            "glBlendFuncSeparate": (GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA, GL.GL_ZERO, GL.GL_ONE),
            "glDepthMask": (GL.GL_FALSE,)}


def _mesh_item(V, F, colour, ghost: bool = False):
    item = gl.GLMeshItem(meshdata=gl.MeshData(vertexes=V, faces=F), smooth=False, shader=_headlight_shader(),
                         color=colour, glOptions=_ghost_options() if ghost else "opaque")
    if ghost:
        item.setDepthValue(10)  # drawn after the opaque items
    return item


def _qmatrix(T) -> QMatrix4x4:
    return QMatrix4x4(*[float(v) for v in np.asarray(T, dtype=float).ravel()])


if gl is not None:

    class _GLView(gl.GLViewWidget):
        """The GL widget: remembers a click (press and release within 4 px) for picking and
        times its paints (``paint_ms``: the last 500 paintGL durations)."""

        def __init__(self, on_click, parent=None):
            super().__init__(parent)
            self._on_click = on_click
            self._press = None
            self.paint_ms = deque(maxlen=500)
            self.paint_times = deque(maxlen=500)

        fitted = False  # the camera was last set by View3D.fit: refit on resize
        on_resize = None

        def mousePressEvent(self, ev):
            self._press = ev.position().toPoint()
            super().mousePressEvent(ev)

        def mouseMoveEvent(self, ev):
            if ev.buttons():
                self.fitted = False  # the user orbits or pans: keep their view
            super().mouseMoveEvent(ev)

        def wheelEvent(self, ev):
            self.fitted = False
            super().wheelEvent(ev)

        def resizeGL(self, w, h):
            super().resizeGL(w, h)
            if self.fitted and self.on_resize is not None:
                self.on_resize()

        def mouseReleaseEvent(self, ev):
            super().mouseReleaseEvent(ev)
            pos = ev.position().toPoint()
            if (self._press is not None and ev.button() == Qt.LeftButton
                    and (pos - self._press).manhattanLength() <= 4):
                self._on_click(pos)
            self._press = None

        def paintGL(self, *args, **kwargs):
            from OpenGL import GL

            t0 = time.perf_counter()
            # the ghosts turn depth writes off and polygon offset on, and pyqtgraph's presets
            # set neither back: the clear needs depth writes, the opaque items no offset
            GL.glDepthMask(GL.GL_TRUE)
            GL.glDisable(GL.GL_POLYGON_OFFSET_FILL)
            super().paintGL(*args, **kwargs)
            t1 = time.perf_counter()
            self.paint_ms.append(1000.0 * (t1 - t0))
            self.paint_times.append(t1)


class View3D(QWidget):
    """The 3D scene panel (see the module docstring)."""

    itemPicked = Signal(str)

    def __init__(self, parent=None, unavailable: Optional[str] = None):
        super().__init__(parent)
        self.reason = gl_unavailable_reason() if unavailable is None else unavailable
        self.product = None
        self.base_dir = None
        self.meshes = {}  # id -> ItemMesh (shapes and markers)
        self.shaped = set()  # ids drawn from a shape
        self.product_item = None  # one GLMeshItem: every drawn item (see _draw_product)
        self.present = set()  # the items present in the plan state shown
        self.poses = {}  # id -> 4x4 or None (hidden)
        self.selected = None
        self.offenders = set()
        self.offence_text = ""  # the offences of the trajectory shown, in words
        self.uncosted = set()
        self.extracted = frozenset()
        self.removed = frozenset()
        self.mode = sc.HIDE
        self.plan = None
        self.scene = None  # TrajectoryScene
        self.traj = None  # the servo Trajectory shown
        self.geometry = None  # RobotGeometry of the trajectory's arm
        self.k = 0
        self.messages = []
        self._robot_key = None
        self._arm_items = []
        self._ghosts = []
        self._traj_items = []
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.bar = QHBoxLayout()
        layout.addLayout(self.bar)
        if self.reason:
            self.view = None
            self.message = QLabel(self.reason)
            self.message.setWordWrap(True)
            self.message.setAlignment(Qt.AlignCenter)
            self.message.setObjectName("view3d_unavailable")
            layout.addWidget(self.message, 1)
            return
        self.message = None
        self.view = _GLView(self._clicked, self)
        self.view.setBackgroundColor(BACKGROUND)
        self.view.on_resize = self.fit
        self.view.opts["fov"] = 40
        layout.addWidget(self.view, 1)
        self._make_bar()
        self._make_static_items()
        self.set_view("iso")

    @property
    def available(self) -> bool:
        return self.view is not None

    # --- toolbar ---------------------------------------------------------------------------------
    def _make_bar(self):
        def button(text, tip, slot):
            b = QToolButton(self)
            b.setText(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            self.bar.addWidget(b)
            return b

        self.fit_button = button("Fit", "Fit the whole scene in the view (F)", self.fit)
        from PySide6.QtGui import QKeySequence, QShortcut

        fit_key = QShortcut(QKeySequence("F"), self.view)
        fit_key.setContext(Qt.WidgetWithChildrenShortcut)
        fit_key.activated.connect(self.fit)
        for name in STANDARD_VIEWS:
            button(name.capitalize(), f"{name} view", lambda _=False, n=name: self.set_view(n))
        self.move_box = QCheckBox("Move extracted out", self)
        self.move_box.setToolTip("Show extracted items moved out along their extraction direction "
                                 "instead of hiding them")
        self.move_box.toggled.connect(lambda on: self.set_mode(sc.MOVE_OUT if on else sc.HIDE))
        self.bar.addWidget(self.move_box)
        self.ghost_box = QCheckBox("Ghosts", self)
        self.ghost_box.setToolTip("The arm at the first (blue) and the last (green) sample")
        self.ghost_box.setChecked(True)
        self.ghost_box.toggled.connect(self.set_ghosts)
        self.bar.addWidget(self.ghost_box)
        self.plan_label = QLabel("", self)
        self.bar.addWidget(self.plan_label)
        self.plan_slider = QSlider(Qt.Horizontal, self)
        self.plan_slider.setToolTip("Step through the plan: the items extracted so far are hidden (or moved out)")
        self.plan_slider.setMinimumWidth(160)
        self.plan_slider.valueChanged.connect(lambda done: self.show_plan_step(self.plan, done))
        self.bar.addWidget(self.plan_slider)
        self.plan_label.setVisible(False)
        self.plan_slider.setVisible(False)
        self.bar.addStretch(1)
        self.status = QLabel("", self)
        self.bar.addWidget(self.status)

    def _make_static_items(self):
        grid = gl.GLGridItem(color=(150, 150, 160, 110))
        grid.setSize(1.6, 1.6)
        grid.setSpacing(0.1, 0.1)
        self.view.addItem(grid)
        self.grid = grid
        axes = np.array([[0, 0, 0], [0.15, 0, 0], [0, 0, 0], [0, 0.15, 0], [0, 0, 0], [0, 0, 0.15]], dtype=float)
        colours = np.array([[1, 0, 0, 1]] * 2 + [[0, 0.7, 0, 1]] * 2 + [[0, 0, 1, 1]] * 2, dtype=float)
        self.view.addItem(gl.GLLinePlotItem(pos=axes, color=colours, mode="lines", width=2, antialias=True))

    # --- product ---------------------------------------------------------------------------------
    def set_product(self, product, base_dir=None, keep_view: bool = False) -> None:
        """Draw ``product`` (its shapes; a marker polygon for an item without one).

        ``keep_view``: the same product edited: keep the camera and the plan state."""
        self.product = product
        self.base_dir = base_dir
        if not keep_view:
            self.extracted, self.removed = frozenset(), frozenset()
        if not self.available:
            return
        self.meshes = {}
        self.shaped = set()
        if product is None:
            self.clear_trajectory()
            self._draw_product()
            return
        try:
            self.meshes = sc.product_meshes(product, base_dir)
        except Exception as exc:  # an unreadable mesh: the validation reports it with its place
            self._note(f"product shapes not drawn: {exc}")
            self.meshes = {}
        self.shaped = set(self.meshes)
        self.meshes.update(sc.item_markers(product, skip=self.shaped))
        self.uncosted = {c for u in product.unions if not getattr(u, "costs", None) for c in u.between}
        self._place_items()
        if not keep_view:
            self.fit()

    def _colour(self, item_id):
        if item_id == self.selected:
            return SELECTED
        if item_id in self.offenders and item_id in self.present:  # an extracted one is in nobody's way
            return OFFENDER
        if item_id in self.uncosted:
            return UNCOSTED
        m = self.meshes.get(item_id)
        return FASTENER if m is not None and m.kind == "fastener" else COMPONENT

    def _recolour(self):
        self._draw_product()

    def item_colour(self, item_id):
        """The colour an item is drawn in (RGBA 0..1), or None when it is not drawn."""
        return self._colour(item_id) if self.poses.get(item_id) is not None else None

    def _draw_product(self):
        """All drawn items as one mesh in world coordinates, a colour per face: one draw
        call for the whole product (redone when the plan state, a colour or the product
        changes, never per frame)."""
        Vs, Fs, Cs, base = [], [], [], 0
        for i, m in self.meshes.items():
            T = self.poses.get(i)
            if T is None or m.F.shape[0] == 0:
                continue
            Vs.append(m.V @ T[:3, :3].T + T[:3, 3])
            Fs.append(m.F + base)
            Cs.append(np.tile(self._colour(i), (m.F.shape[0], 1)))
            base += m.V.shape[0]
        if self.product_item is not None:
            self.view.removeItem(self.product_item)
            self.product_item = None
        if not Vs:
            return
        md = gl.MeshData(vertexes=np.vstack(Vs), faces=np.vstack(Fs), faceColors=np.vstack(Cs).astype(float))
        self.product_item = gl.GLMeshItem(meshdata=md, smooth=False, shader=_headlight_shader(), glOptions="opaque")
        self.view.addItem(self.product_item)

    def set_selected(self, item_id: Optional[str]) -> None:
        self.selected = item_id
        if self.available:
            self._recolour()

    def set_offenders(self, ids) -> None:
        """Mark these item ids (SPEC §7 offenders) in red."""
        self.offenders = set(ids or ())
        if self.available:
            self._recolour()

    def set_plan_state(self, extracted=(), removed=()) -> None:
        """Show the product after extracting ``extracted`` and removing ``removed``."""
        self.extracted, self.removed = frozenset(extracted), frozenset(removed)
        if self.available:
            self._place_items()

    def set_plan(self, plan) -> None:
        """Step through ``plan`` with the toolbar's plan slider (None: no plan, all present)."""
        self.plan = plan
        if not self.available:
            return
        n = len(plan.steps) if plan is not None else 0
        self.plan_slider.blockSignals(True)
        self.plan_slider.setRange(0, n)
        self.plan_slider.setValue(0)
        self.plan_slider.blockSignals(False)
        self.plan_slider.setVisible(plan is not None)
        self.plan_label.setVisible(plan is not None)
        if plan is None:
            self.set_plan_state()
        else:
            self.show_plan_step(plan, 0)

    def show_plan_step(self, plan, done: int) -> None:
        """The product after the first ``done`` steps of ``plan`` (0: as it starts)."""
        from ..core.planning.plan import state_after

        if plan is None:
            return
        done = int(np.clip(done, 0, len(plan.steps)))
        state = state_after(plan.start, plan.steps[:done])
        self.set_plan_state(state.extracted, state.removed)
        if self.available and plan is self.plan:
            self.plan_slider.blockSignals(True)
            self.plan_slider.setValue(done)
            self.plan_slider.blockSignals(False)
            nxt = plan.steps[done] if done < len(plan.steps) else None
            self.plan_label.setText(f"plan: {done}/{len(plan.steps)} steps done"
                                    + (f" · next: {nxt.action} {nxt.item}" if nxt is not None else ""))

    def set_mode(self, mode: str) -> None:
        self.mode = mode
        if self.available:
            if self.move_box.isChecked() != (mode == sc.MOVE_OUT):
                self.move_box.setChecked(mode == sc.MOVE_OUT)
            self._place_items()

    def _place_items(self):
        if self.product is None:
            self.poses = {}
            return
        self.poses = sc.item_poses(self.product, self.meshes, self.extracted, self.removed, self.mode)
        self.present = sc.present_items(self.product, self.extracted, self.removed)
        self._draw_product()

    # --- trajectory ------------------------------------------------------------------------------
    def set_ghosts(self, on: bool) -> None:
        """Show or hide the arm's ghosts at the first and last sample."""
        if not self.available:
            return
        if self.ghost_box.isChecked() != bool(on):
            self.ghost_box.setChecked(bool(on))
        for g in self._ghosts:
            g.setVisible(bool(on))

    def set_trajectory(self, traj, task=None, offences=None) -> None:
        """Show a servo trajectory (``task``: its ServoTask; made from the product if None;
        ``offences``: its SPEC §7 offences when the caller has them, else computed here)."""
        if not self.available:
            return
        self.clear_trajectory()
        self.traj = traj
        if traj is None:
            return
        if task is None:
            from ..core.servo.tasks import ServoInputError, make_task

            try:
                task = make_task(self.product, traj.item, traj.tool)
            except ServoInputError as exc:
                self._note(f"no 3D trajectory: {exc}")
                return
        geometry = None
        if task.robot is not None:
            key = (task.robot.digest(), task.robot.urdf_path, task.robot.joint_id, task.robot.jMc.tobytes())
            if key != self._robot_key or self.geometry is None:
                try:
                    self.geometry = robot_geometry(task.robot)
                    self._robot_key = key
                except Exception as exc:  # RobotError: a mesh that cannot be read
                    self._note(f"robot not drawn: {exc}")
                    self.geometry, self._robot_key = None, None
            geometry = self.geometry
        self.scene = sc.trajectory_scene(traj, task, geometry)
        self._build_trajectory_items(geometry)
        if offences is not None:
            self.offence_text = "; ".join(o.reason() for o in offences)
            self.set_offenders({o.item for o in offences})
        else:
            self.set_offenders(self._offenders_of(traj))
        self.set_sample(0)

    def _offenders_of(self, traj) -> set:
        """The SPEC §7 offenders of the trajectory shown (none when the product has no
        shapes or servo.geometry is off)."""
        if self.product is None or traj is None or traj.samples == 0:
            return set()
        from ..core.servo.costs import compute_offenders

        try:
            offences = compute_offenders(self.product, {(traj.item, traj.tool): traj})
        except Exception as exc:  # a shape the checks cannot use: validation reports it
            self._note(f"offenders not checked: {exc}")
            return set()
        found = offences.get((traj.item, traj.tool), [])
        self.offence_text = "; ".join(o.reason() for o in found)
        return {o.item for o in found}

    def clear_trajectory(self) -> None:
        if not self.available:
            return
        for item in self._arm_items + self._ghosts + self._traj_items:
            self.view.removeItem(item)
        self._arm_items, self._ghosts, self._traj_items = [], [], []
        self.scene = None
        self.traj = None
        self.k = 0

    def _add(self, item, bucket):
        self.view.addItem(item)
        bucket.append(item)
        return item

    def _build_trajectory_items(self, geometry: Optional[RobotGeometry]):
        s = self.scene
        n = s.samples
        self.arm_meshes = []
        if geometry is not None and n:
            for i, shape in enumerate(geometry.shapes):
                V, F = link_triangles(shape)
                self.arm_meshes.append((V, F))
                colour = tuple(shape.rgba) if any(c != 1.0 for c in shape.rgba[:3]) else ARM
                self._add(_mesh_item(V, F, colour), self._arm_items)
            for k, ghost_colour in ((0, START_GHOST), (n - 1, END_GHOST)):  # one mesh per ghost
                Vg, Fg, base = [], [], 0
                for (V, F), T in zip(self.arm_meshes, s.link_poses[k]):
                    Vg.append(V @ T[:3, :3].T + T[:3, 3])
                    Fg.append(F + base)
                    base += V.shape[0]
                g = _mesh_item(np.vstack(Vg), np.vstack(Fg), ghost_colour, ghost=True)
                g.setVisible(self.ghost_box.isChecked())
                self._add(g, self._ghosts)
        self.segment_item = self._add(gl.GLLinePlotItem(pos=np.zeros((0, 3)), mode="lines",
                                                        color=(0.3, 0.3, 0.35, 1), width=4, antialias=True),
                                      self._traj_items)
        V, F = box_triangles(geometry.camera_box if geometry is not None else (0.06, 0.04, 0.04))
        self.camera_item = self._add(_mesh_item(V, F, CAMERA_BOX_COLOUR), self._traj_items)
        self.frustum_item = self._add(gl.GLLinePlotItem(pos=np.zeros((0, 3)), mode="lines", color=FRUSTUM,
                                                        width=2, antialias=True), self._traj_items)
        self.sight_item = self._add(gl.GLLinePlotItem(pos=np.zeros((0, 3)), mode="lines", color=SIGHT,
                                                      width=1, antialias=True), self._traj_items)
        if n > 1:
            self._add(gl.GLLinePlotItem(pos=s.path, mode="line_strip", color=PATH, width=2, antialias=True),
                      self._traj_items)
        self._add(gl.GLLinePlotItem(pos=_frustum_lines(s.goal[:3, 3], s.goal_frustum), mode="lines", color=GOAL,
                                    width=1.5, antialias=True), self._traj_items)
        self._add(gl.GLLinePlotItem(pos=_axes_lines(s.goal, 0.05), color=_AXES_COLOURS, mode="lines", width=3,
                                    antialias=True), self._traj_items)
        colours = np.array([FEATURE_COLOURS[j % len(FEATURE_COLOURS)] for j in range(len(s.points_w))], dtype=float)
        if len(s.points_w):
            self._add(gl.GLScatterPlotItem(pos=s.points_w, color=colours, size=8, pxMode=True), self._traj_items)

    def set_sample(self, k: int) -> None:
        """Show sample k of the trajectory (clamped)."""
        s = self.scene
        if not self.available or s is None or s.samples == 0:
            return
        k = int(np.clip(k, 0, s.samples - 1))
        self.k = k
        for i, item in enumerate(self._arm_items):
            item.setTransform(_qmatrix(s.link_poses[k, i]))
        if s.segments.shape[1]:
            self.segment_item.setData(pos=s.segments[k].reshape(-1, 3))
        wMc = s.camera_poses[k]
        self.camera_item.setTransform(_qmatrix(wMc))
        self.frustum_item.setData(pos=_frustum_lines(wMc[:3, 3], s.frustums[k]))
        if len(s.points_w):
            self.sight_item.setData(pos=s.lines_of_sight(k).reshape(-1, 3))
        text = f"{s.item} / {s.tool} · sample {k}/{s.samples - 1}"
        if self.offenders:
            text += " · offenders (red): " + ", ".join(sorted(self.offenders))
        self.status.setText(text)
        self.status.setToolTip(self.offence_text)

    # --- camera of the view ----------------------------------------------------------------------
    def bounds(self):
        """(lo, hi) of what is drawn: present items, the arm at its ghosts and now, the path."""
        pts = []
        for i, m in self.meshes.items():
            T = self.poses.get(i) if self.poses else m.pose
            if T is not None:
                pts.append(m.V @ T[:3, :3].T + T[:3, 3])
        s = self.scene
        if s is not None and s.samples:
            pts.append(s.path)
            if s.link_poses.shape[1]:
                for k in {0, s.samples - 1, self.k}:
                    pts.append(s.link_poses[k, :, :3, 3])
            pts.append(s.frustums[self.k])
        if not pts:
            return np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 0.5])
        P = np.vstack(pts)
        return P.min(axis=0), P.max(axis=0)

    def fit(self) -> None:
        """Everything drawn (``bounds``) in the view, from the current direction. The view
        keeps fitting itself when it is resized until the user orbits, pans or zooms."""
        if not self.available:
            return
        lo, hi = self.bounds()
        centre = (lo + hi) / 2.0
        radius = max(0.05, float(np.linalg.norm(hi - lo)) / 2.0)
        fov = math.radians(self.view.opts["fov"])  # pyqtgraph's fov is the horizontal one
        h_over_w = max(self.view.height(), 1) / max(self.view.width(), 1)
        half = math.atan(math.tan(fov / 2) * min(1.0, h_over_w))
        self.view.setCameraPosition(pos=QVector3D(*[float(c) for c in centre]),
                                    distance=1.02 * radius / math.sin(half))
        self.view.fitted = True

    def set_view(self, name: str) -> None:
        """A standard view: top, front, side or iso (then fitted)."""
        if not self.available:
            return
        elevation, azimuth = STANDARD_VIEWS[name]
        self.view.setCameraPosition(elevation=elevation, azimuth=azimuth)
        self.fit()

    # --- picking ---------------------------------------------------------------------------------
    def ray_at(self, pos: QPoint):
        """World ray (origin, direction) under a widget position."""
        v = self.view
        w, h = max(v.width(), 1), max(v.height(), 1)
        proj = v.projectionMatrix((0, 0, w, h), (0, 0, w, h))
        M = np.array((proj * v.viewMatrix()).data(), dtype=float).reshape(4, 4).T
        inv = np.linalg.inv(M)
        x = 2.0 * (pos.x() + 0.5) / w - 1.0
        y = 1.0 - 2.0 * (pos.y() + 0.5) / h
        a = inv @ np.array([x, y, -1.0, 1.0])
        b = inv @ np.array([x, y, 1.0, 1.0])
        a, b = a[:3] / a[3], b[:3] / b[3]
        return a, (b - a) / np.linalg.norm(b - a)

    def pick_at(self, pos: QPoint) -> Optional[str]:
        """The id of the present item under a widget position, or None."""
        if not self.available or not self.meshes:
            return None
        origin, direction = self.ray_at(pos)
        hit = sc.pick(origin, direction, self.meshes, self.poses)
        return hit[0] if hit else None

    def project(self, point) -> tuple:
        """Widget position (x, y) of a world point, as the view draws it."""
        v = self.view
        w, h = max(v.width(), 1), max(v.height(), 1)
        proj = v.projectionMatrix((0, 0, w, h), (0, 0, w, h))
        M = np.array((proj * v.viewMatrix()).data(), dtype=float).reshape(4, 4).T
        c = M @ np.append(np.asarray(point, dtype=float), 1.0)
        ndc = c[:3] / c[3]
        return (ndc[0] + 1.0) / 2.0 * w - 0.5, (1.0 - ndc[1]) / 2.0 * h - 0.5

    def _clicked(self, pos: QPoint):
        item = self.pick_at(pos)
        if item is not None:
            self.set_selected(item)
            self.itemPicked.emit(item)

    # --- images ----------------------------------------------------------------------------------
    def image(self):
        """The view as drawn now (QImage), or None without OpenGL."""
        if not self.available:
            return None
        return self.view.grabFramebuffer()

    def export_png(self, path) -> str:
        """Save the view as a PNG; raises ExportError with the path when it cannot."""
        from .exporting import ExportError

        if not self.available:
            raise ExportError(f"cannot export {path}: {self.reason}")
        img = self.image()
        if img is None or img.isNull() or not img.save(str(path), "PNG"):
            raise ExportError(f"cannot write {path}")
        return str(path)

    def can_render(self) -> bool:
        """True when the view can draw images now (OpenGL, and its GL context made: the view
        has been shown once)."""
        return self.available and self.view.isValid() and self.scene is not None

    def frame_bgr(self, k: int, height: int, width: Optional[int] = None) -> np.ndarray:
        """The view at sample k as a BGR array of ``height`` × ``width`` pixels (default width
        4/3 of the height), the view scaled to fit and centred on the background colour: every
        frame of a video has the same size whatever the widget's."""
        import cv2

        width = int(width) if width else int(round(height * 4 / 3))
        self.set_sample(k)
        img = self.image()
        img = img.convertToFormat(img.Format.Format_RGB888)
        arr = np.frombuffer(img.constBits(), dtype=np.uint8).reshape(img.height(), img.bytesPerLine())
        arr = arr[:, : img.width() * 3].reshape(img.height(), img.width(), 3)[:, :, ::-1]
        scale = min(height / arr.shape[0], width / arr.shape[1])
        w, h = max(1, int(arr.shape[1] * scale)), max(1, int(arr.shape[0] * scale))
        small = cv2.resize(np.ascontiguousarray(arr), (w, h), interpolation=cv2.INTER_AREA)
        out = np.empty((int(height), width, 3), dtype=np.uint8)
        out[:] = BACKGROUND[::-1]
        y0, x0 = (int(height) - h) // 2, (width - w) // 2
        out[y0:y0 + h, x0:x0 + w] = small
        return out

    def _note(self, message: str):
        self.messages.append(message)
        if self.available:
            self.status.setText(message)


_AXES_COLOURS = np.array([[1, 0, 0, 1]] * 2 + [[0, 0.7, 0, 1]] * 2 + [[0, 0, 1, 1]] * 2, dtype=float)


def _axes_lines(T, length: float) -> np.ndarray:
    o = T[:3, 3]
    return np.array([o, o + length * T[:3, 0], o, o + length * T[:3, 1], o, o + length * T[:3, 2]])


def _frustum_lines(centre, corners) -> np.ndarray:
    """Segments (16, 3): centre to each corner, and the corners' rectangle."""
    out = []
    for c in corners:
        out += [centre, c]
    for i in range(4):
        out += [corners[i], corners[(i + 1) % 4]]
    return np.asarray(out, dtype=float)


def follow_playback(view: View3D, servo_panel) -> None:
    """Make ``view`` follow a ServoPanel: its trajectory and product, its slider and timer
    (every shown sample, through ``frameChanged``)."""

    def on_frame(k):
        traj = servo_panel.traj
        if traj is None:
            return
        if view.traj is not traj:
            if servo_panel.product is not None and servo_panel.product is not view.product:
                view.set_product(servo_panel.product, view.base_dir)
            known = getattr(servo_panel, "offences_known", False)
            view.set_trajectory(traj, offences=servo_panel.offences if known else None)
        view.set_sample(k)

    servo_panel.frameChanged.connect(on_frame)
