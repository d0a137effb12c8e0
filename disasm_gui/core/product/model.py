"""The product model: plain dataclasses, as SPEC §1 describes a product file.

Everything here is data. Loading and saving live in ``productfile``, the rules in
``validation``, the hierarchy questions (parent, inside, ...) in ``hierarchy``.
Order in each list is the file order, which is the order of matrix rows.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Optional

# numpy is imported inside the few functions that compute with it: reading and validating
# a product (``disasm validate``) never needs it.

DEFAULT_STANDOFF = 0.3
DEFAULT_HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
DEFAULT_FEATURES = (
    (-0.02, -0.02, 0.0),
    (0.02, -0.02, 0.0),
    (0.02, 0.02, 0.0),
    (-0.02, 0.02, 0.0),
)


@dataclass
class Pose:
    """Position (m) and roll-pitch-yaw (rad, R = Rz(y)·Ry(p)·Rx(r)) in the world frame."""

    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The 4×4 homogeneous transform of this pose."""
        return pose_matrix(self.xyz, self.rpy)


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation matrix R = Rz(yaw)·Ry(pitch)·Rx(roll) (URDF convention)."""
    import numpy as np

    r, p, y = (float(a) for a in rpy)
    cr, sr = np.cos(r), np.sin(r)
    cp, sp = np.cos(p), np.sin(p)
    cy, sy = np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def pose_matrix(xyz, rpy) -> np.ndarray:
    import numpy as np

    m = np.eye(4)
    m[:3, :3] = rpy_matrix(rpy)
    m[:3, 3] = np.asarray(xyz, dtype=float)
    return m


@dataclass
class Tool:
    id: str
    name: str = ""
    change_cost: float = 0.0
    standoff: float = DEFAULT_STANDOFF
    yaw: float = 0.0

    def __post_init__(self):
        if not self.name:
            self.name = self.id


BOX = "box"
CYLINDER = "cylinder"
SPHERE = "sphere"
MESH = "mesh"
SHAPE_KINDS = (BOX, CYLINDER, SPHERE, MESH)
DEFAULT_EXTRACT = {"z": (0.0, 0.0, 1.0)}  # SPEC §6: item +z, the side the camera looks from


@dataclass
class Shape:
    """An item's solid (SPEC §6), in the item frame: a box (sx, sy, sz) centred on the
    origin, a cylinder along z (radius, length) centred, a sphere (radius), or a triangle
    mesh file (relative to the product file) times ``scale``."""

    kind: str = BOX
    size: tuple = (0.0, 0.0, 0.0)  # box
    radius: float = 0.0  # cylinder, sphere
    length: float = 0.0  # cylinder
    mesh: str = ""  # mesh file as written
    scale: float = 1.0  # mesh


@dataclass
class GeometrySettings:
    tolerance: float = 0.001  # T (m), SPEC §6


@dataclass
class Component:
    id: str
    name: str = ""
    pose: Optional[Pose] = None
    features: Optional[list] = None  # list of [x, y, z]; None means the default square
    shape: Optional[Shape] = None
    extract: Optional[dict] = None  # label -> (x, y, z) as written; None means DEFAULT_EXTRACT

    def extract_directions(self) -> dict:
        """label -> unit direction in the item frame (SPEC §6; zero vectors are a validation
        problem and are left out here)."""
        import numpy as np

        out = {}
        for label, d in (self.extract if self.extract is not None else DEFAULT_EXTRACT).items():
            v = np.asarray(d, dtype=float)
            n = float(np.linalg.norm(v))
            if n > 0:
                out[label] = v / n
        return out

    def __post_init__(self):
        if not self.name:
            self.name = self.id

    def feature_points(self) -> np.ndarray:
        return feature_points(self.features)


@dataclass
class Fastener:
    id: str
    name: str = ""
    fastens: list = field(default_factory=list)  # component ids
    costs: dict = field(default_factory=dict)  # tool id -> base cost
    pose: Optional[Pose] = None
    features: Optional[list] = None
    shape: Optional[Shape] = None

    def __post_init__(self):
        if not self.name:
            self.name = self.id

    def feature_points(self) -> np.ndarray:
        return feature_points(self.features)


@dataclass
class Subassembly:
    id: str
    name: str = ""
    members: list = field(default_factory=list)  # ids of components, fasteners, subassemblies
    pose: Optional[Pose] = None
    features: Optional[list] = None

    def __post_init__(self):
        if not self.name:
            self.name = self.id

    def feature_points(self) -> np.ndarray:
        return feature_points(self.features)


CONTACT = "contact"
CLOSURE = "closure"
UNION_KINDS = (CONTACT, CLOSURE)


@dataclass
class Union:
    """A union between two components. For a closure, ``between[0]`` closes ``between[1]``."""

    between: tuple  # (component id, component id), as written in the file
    kind: str = CONTACT
    costs: dict = field(default_factory=dict)  # tool id -> base cost
    route: Optional[object] = None  # None, one label (str) or a list of labels, as written

    def route_labels(self) -> tuple:
        """The route labels of this closure (SPEC §6: one label or a list), () without route."""
        if self.route is None:
            return ()
        if isinstance(self.route, (list, tuple)):
            return tuple(self.route)
        return (self.route,)

    @property
    def a(self) -> str:
        return self.between[0]

    @property
    def b(self) -> str:
        return self.between[1]

    def label(self) -> str:
        sign = "→" if self.kind == CLOSURE else "–"
        text = f"{self.between[0]} {sign} {self.between[1]}"
        return text + (f" [{self.route}]" if self.route else "")


ARM = "arm"
FREE_CAMERA = "free_camera"


@dataclass
class Robot:
    type: str = ARM  # "arm" (a URDF) or "free_camera"
    urdf: str = "ur5"
    tip_frame: str = "tool0"
    home: tuple = DEFAULT_HOME
    hand_eye: Pose = field(default_factory=lambda: Pose((0.0, 0.0, 0.05), (0.0, 0.0, 0.0)))
    start: Optional[Pose] = None  # free camera start pose


@dataclass
class Camera:
    fx: float = 800.0
    fy: float = 800.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    calibration: Optional[str] = None  # the file the intrinsics were read from, if any

    def matrix(self) -> np.ndarray:
        import numpy as np

        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


INTERACTION_MODES = ("current", "desired", "mean")


@dataclass
class ServoSettings:
    enabled: bool = True
    gain: float = 1.0
    dt: float = 0.04
    max_iterations: int = 1000
    tolerance: float = 0.5
    interaction: str = "current"
    k_r: float = 0.5
    k_v: float = 0.5
    weight: float = 1.0
    geometry: bool = True  # SPEC §7: occlusion and collision checks when the product has shapes


@dataclass
class PlannerSettings:
    initial_tool: Optional[str] = None


@dataclass
class Product:
    name: str = "Untitled product"
    tools: list = field(default_factory=list)
    components: list = field(default_factory=list)
    fasteners: list = field(default_factory=list)
    subassemblies: list = field(default_factory=list)
    unions: list = field(default_factory=list)
    robot: Robot = field(default_factory=Robot)
    camera: Camera = field(default_factory=Camera)
    servo: ServoSettings = field(default_factory=ServoSettings)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    geometry: GeometrySettings = field(default_factory=GeometrySettings)
    source: Optional[str] = field(default=None, compare=False)  # file it was loaded from
    # Which optional sections the file spelled out, so a save writes them back as they were.
    explicit_sections: set = field(default_factory=set, compare=False)

    # --- look-ups -------------------------------------------------------------------------
    def tool_ids(self) -> list:
        return [t.id for t in self.tools]

    def component_ids(self) -> list:
        return [c.id for c in self.components]

    def fastener_ids(self) -> list:
        return [f.id for f in self.fasteners]

    def subassembly_ids(self) -> list:
        return [s.id for s in self.subassemblies]

    def tool(self, tool_id: str) -> Tool:
        return _find(self.tools, tool_id)

    def component(self, item_id: str) -> Component:
        return _find(self.components, item_id)

    def fastener(self, item_id: str) -> Fastener:
        return _find(self.fasteners, item_id)

    def subassembly(self, item_id: str) -> Subassembly:
        return _find(self.subassemblies, item_id)

    def item(self, item_id: str):
        """A component, fastener, subassembly or tool by id, or None."""
        for group in (self.components, self.fasteners, self.subassemblies, self.tools):
            for it in group:
                if it.id == item_id:
                    return it
        return None

    def kind_of(self, item_id: str) -> Optional[str]:
        """'component', 'fastener', 'subassembly', 'tool' or None."""
        for kind, group in (
            ("component", self.components),
            ("fastener", self.fasteners),
            ("subassembly", self.subassemblies),
            ("tool", self.tools),
        ):
            if any(it.id == item_id for it in group):
                return kind
        return None

    def all_ids(self) -> list:
        return self.tool_ids() + self.component_ids() + self.fastener_ids() + self.subassembly_ids()

    def copy(self) -> "Product":
        return copy.deepcopy(self)


def _find(group, item_id):
    for it in group:
        if it.id == item_id:
            return it
    raise KeyError(item_id)


def feature_points(features) -> np.ndarray:
    """Feature points (N×3) in the item frame; the default 0.04 m square if None."""
    import numpy as np

    if features is None:
        return np.array(DEFAULT_FEATURES, dtype=float)
    return np.asarray(features, dtype=float).reshape(-1, 3)
