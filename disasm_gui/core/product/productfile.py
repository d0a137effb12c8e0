"""Reading and writing product files (SPEC §1, ``format: disasm-product/1``, YAML).

Loading goes in three stages, each collecting every problem it finds rather than stopping
at the first:

1. ``parse_yaml``: text → plain Python data plus a {document path: line} map.
2. ``product_from_data``: data → ``Product``, checking keys and types (structure).
3. ``validation.validate_product``: the semantic rules (ids, references, hierarchy, ...).

``load_product`` raises ``ProductError`` (never anything else) when any stage found a problem.
Saving writes a temporary file next to the target and renames it over (atomic).
"""

from __future__ import annotations

import gc
import math
from pathlib import Path

from .model import (
    ARM,
    BOX,
    CYLINDER,
    FREE_CAMERA,
    MESH,
    SHAPE_KINDS,
    SPHERE,
    GeometrySettings,
    Shape,
    Camera,
    Component,
    Fastener,
    PlannerSettings,
    Pose,
    Product,
    Robot,
    ServoSettings,
    Subassembly,
    Tool,
    Union,
)
from .problems import Problem, ProductError, one_line
from . import files, yamlsubset
from .validation import plain_floats, validate_product

FORMAT = "disasm-product/1"
MAX_FILE_BYTES = 16 * 1024 * 1024  # a 1000-component product is about 0.3 MB

TOP_KEYS = (
    "format", "name", "tools", "components", "fasteners", "subassemblies", "unions",
    "robot", "camera", "servo", "planner", "geometry",
)
TOOL_KEYS = ("id", "name", "change_cost", "standoff", "yaw")
COMPONENT_KEYS = ("id", "name", "pose", "features", "shape", "extract")
FASTENER_KEYS = ("id", "name", "fastens", "costs", "pose", "features", "shape")
SUBASSEMBLY_KEYS = ("id", "name", "members", "pose", "features")
UNION_KEYS = ("between", "kind", "costs", "route")
ARM_KEYS = ("type", "urdf", "tip_frame", "home", "hand_eye")
FREE_CAMERA_KEYS = ("type", "start")
CAMERA_KEYS = ("fx", "fy", "cx", "cy", "width", "height")
SERVO_KEYS = (
    "enabled", "gain", "dt", "max_iterations", "tolerance", "interaction", "k_r", "k_v", "weight",
    "geometry",
)
GEOMETRY_KEYS = ("tolerance",)
CYLINDER_KEYS = ("radius", "length")
PLANNER_KEYS = ("initial_tool",)
POSE_KEYS = ("xyz", "rpy")


# --------------------------------------------------------------------------------------------
# Stage 1: YAML text -> data + line map
# --------------------------------------------------------------------------------------------
def parse_yaml(text, file=None):
    """Parse YAML text. Returns (data, lines, problems); data is None when it cannot be read.

    Tags, merge keys, alias bombs and deep nesting are refused (``yamlnodes``)."""
    from . import yamlnodes

    root, problems = yamlnodes.compose(text, file)
    if root is None:
        return None, {}, problems
    return yamlnodes.to_data(root, file)


def _parse(text, file):
    """(data, problems, lines()) where lines() builds the {path: line} map on demand.

    Text in the subset of YAML that product files are written in is read by ``yamlsubset``
    (the same data and lines, without PyYAML's node tree, and without importing PyYAML:
    ``disasm validate`` does not pay for it); anything else by PyYAML (``yamlnodes``)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            pass  # compose says where
    if isinstance(text, str):
        try:
            fast = yamlsubset.read(text)
        except Exception:  # noqa: BLE001 - a slip of the fast reader must not lose a file PyYAML reads
            fast = None
        if fast is not None:
            data, lines = fast
            return data, [], lines
    from . import yamlnodes

    root, problems = yamlnodes.compose(text, file)
    if root is None:
        return None, problems, dict
    data, problems, tree = yamlnodes.read_data(root, file)
    return data, problems, lambda: yamlnodes.line_map(root, tree)


# --------------------------------------------------------------------------------------------
# Stage 2: data -> Product (keys and types)
# --------------------------------------------------------------------------------------------
class _Reader:
    """Typed getters that record a problem (and return a default) instead of raising."""

    def __init__(self, file):
        self.file = file
        self.problems = []

    def problem(self, path, message):
        self.problems.append(Problem(message, path, self.file))

    def mapping(self, value, path, allowed, what):
        if not isinstance(value, dict):
            self.problem(path, f"{what} must be a mapping of keys to values, not {_type_name(value)}")
            return None
        for key in value:
            if key not in allowed:
                import difflib

                close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
                hint = f"did you mean '{close[0]}'? " if close else ""
                self.problem(_join(path, key), f"unknown key '{key}' in {what} ({hint}allowed: {', '.join(allowed)})")
        return value

    def sequence(self, value, path, what):
        if value is None:
            return []
        if not isinstance(value, list):
            self.problem(path, f"{what} must be a list, not {_type_name(value)}")
            return []
        return value

    def string(self, value, path, what, default=None, allow_none=False):
        if value is None:
            if allow_none:
                return None
            if default is not None:
                return default
            self.problem(path, f"{what} is missing")
            return default
        if not isinstance(value, str):
            self.problem(path, f"{what} must be text, not {_type_name(value)} {value!r}")
            return default
        return value

    def number(self, value, path, what, default=None):
        if value is None and default is not None:
            return default
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if value is None:
                self.problem(path, f"{what} is missing")
            else:
                self.problem(path, f"{what} must be a number, not {_type_name(value)} {value!r}")
            return default
        try:
            f = float(value)
        except OverflowError:
            self.problem(path, f"{what} is too large a number")
            return default
        if not math.isfinite(f):
            self.problem(path, f"{what} must be a finite number, not {value!r}")
            return default
        return f

    def integer(self, value, path, what, default=None):
        if value is None and default is not None:
            return default
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and math.isfinite(value) and value == int(value):
                return int(value)
            self.problem(path, f"{what} must be a whole number, not {_type_name(value)} {value!r}")
            return default
        if abs(value) > 10**12:
            self.problem(path, f"{what} is too large a number")
            return default
        return value

    def boolean(self, value, path, what, default):
        if value is None:
            return default
        if not isinstance(value, bool):
            self.problem(path, f"{what} must be true or false, not {value!r}")
            return default
        return value

    def vector(self, value, path, what, size=None, default=None):
        if value is None and default is not None:
            return default
        if not isinstance(value, list):
            self.problem(path, f"{what} must be a list of numbers, not {_type_name(value)}")
            return default
        if size is not None and len(value) != size:
            self.problem(path, f"{what} must have {size} numbers, not {len(value)}")
            return default
        plain = plain_floats(value)  # number()'s values, all at once; else entry by entry, for the problems
        if plain is not None:
            return plain
        out = [self.number(v, f"{path}[{i}]", f"{what} entry {i}") for i, v in enumerate(value)]
        if any(v is None for v in out):
            return default
        return tuple(out)

    def pose(self, value, path, what):
        if value is None:
            return None
        if self.mapping(value, path, POSE_KEYS, what) is None:
            return None
        xyz = self.vector(value.get("xyz"), _join(path, "xyz"), f"{what} xyz", 3, (0.0, 0.0, 0.0))
        rpy = self.vector(value.get("rpy"), _join(path, "rpy"), f"{what} rpy", 3, (0.0, 0.0, 0.0))
        return Pose(xyz if xyz is not None else (0.0, 0.0, 0.0), rpy if rpy is not None else (0.0, 0.0, 0.0))

    def features(self, value, path):
        if value is None:
            return None
        if not isinstance(value, list) or not value:
            self.problem(path, "features must be a non-empty list of [x, y, z] points")
            return None
        points = [self.vector(p, f"{path}[{i}]", f"feature point {i}", 3) for i, p in enumerate(value)]
        if any(p is None for p in points):
            return None
        return [list(p) for p in points]

    def shape(self, value, path):
        """SPEC §6: {box: [sx, sy, sz]}, {cylinder: {radius, length}}, {sphere: r},
        {mesh: FILE, scale: s}."""
        if value is None:
            return None
        if not isinstance(value, dict):
            self.problem(path, f"shape must be a mapping such as {{box: [sx, sy, sz]}}, not {_type_name(value)}")
            return None
        kinds = [k for k in value if k in SHAPE_KINDS]
        if len(kinds) != 1:
            self.problem(path, "shape must have exactly one of box, cylinder, sphere, mesh")
            return None
        kind = kinds[0]
        allowed = (kind, "scale") if kind == MESH else (kind,)
        if self.mapping(value, path, allowed, f"a {kind} shape") is None:
            return None
        v = value[kind]
        where = _join(path, kind)
        if kind == BOX:
            size = self.vector(v, where, "box size", 3)
            return Shape(kind=BOX, size=size) if size is not None else None
        if kind == SPHERE:
            radius = self.number(v, where, "sphere radius")
            return Shape(kind=SPHERE, radius=radius) if radius is not None else None
        if kind == CYLINDER:
            if self.mapping(v, where, CYLINDER_KEYS, "a cylinder") is None:
                return None
            radius = self.number(v.get("radius"), _join(where, "radius"), "cylinder radius")
            length = self.number(v.get("length"), _join(where, "length"), "cylinder length")
            for key in CYLINDER_KEYS:
                if key not in v:
                    self.problem(_join(where, key), f"a cylinder needs its {key}")
            if radius is None or length is None:
                return None
            return Shape(kind=CYLINDER, radius=radius, length=length)
        name = self.string(v, where, "mesh file")
        scale = self.number(value.get("scale"), _join(path, "scale"), "mesh scale", 1.0)
        if not name:
            if v is not None and name == "":
                self.problem(where, "mesh file name is empty")
            return None
        return Shape(kind=MESH, mesh=name, scale=scale if scale is not None else 1.0)

    def extract(self, value, path):
        """label -> direction (x, y, z) in the item frame."""
        if value is None:
            return None
        if not isinstance(value, dict) or not value:
            self.problem(path, "extract must be a non-empty mapping of label to direction [x, y, z]")
            return None
        out = {}
        for label, d in value.items():
            v = self.vector(d, _join(path, label), f"extract direction '{label}'", 3)
            if v is not None:
                out[str(label)] = v
        return out

    def costs(self, value, path):
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.problem(path, f"costs must be a mapping of tool id to cost, not {_type_name(value)}")
            return {}
        plain = plain_floats(value.values())  # number()'s values, all at once; else one by one
        if plain is not None:
            return dict(zip(value, plain))
        out = {}
        for tool, cost in value.items():
            c = self.number(cost, _join(path, tool), f"cost of tool '{tool}'")
            if c is not None:
                out[tool] = c
        return out


def _join(path, key):
    return f"{path}.{key}" if path else str(key)


def _type_name(value):
    return {
        dict: "a mapping", list: "a list", str: "text", bool: "true/false", int: "a number",
        float: "a number", type(None): "nothing",
    }.get(type(value), type(value).__name__)


def product_from_data(data, file=None, base_dir=None):
    """Build a Product from parsed data.

    Returns (product or None, structural problems, index) where index maps each list section
    to the file indices of the entries that became model objects.
    """
    r = _Reader(file)
    if r.mapping(data, "", TOP_KEYS, "a product file") is None:
        return None, r.problems, None
    fmt = data.get("format")
    if fmt is None:
        r.problem("format", f"format is missing (it must be '{FORMAT}')")
    elif fmt != FORMAT:
        r.problem("format", f"format must be '{FORMAT}', not {fmt!r}")
    product = Product(name=r.string(data.get("name"), "name", "name", default="Untitled product"))
    index = {"tools": [], "components": [], "fasteners": [], "subassemblies": [], "unions": []}
    product.source = file
    product.explicit_sections = {k for k in ("robot", "camera", "servo", "planner", "geometry") if k in data}
    if "tools" not in data:
        r.problem("tools", "tools is missing (a list of tools, may be empty)")
    if "components" not in data:
        r.problem("components", "components is missing (a list of components)")

    for i, t in enumerate(r.sequence(data.get("tools"), "tools", "tools")):
        p = f"tools[{i}]"
        if r.mapping(t, p, TOOL_KEYS, "a tool") is None:
            continue
        tid = r.string(t.get("id"), f"{p}.id", "the tool id", default="")
        index["tools"].append(i)
        product.tools.append(
            Tool(
                id=tid,
                name=r.string(t.get("name"), f"{p}.name", "name", default=tid) or tid,
                change_cost=r.number(t.get("change_cost"), f"{p}.change_cost", "change_cost", 0.0),
                standoff=r.number(t.get("standoff"), f"{p}.standoff", "standoff", 0.3),
                yaw=r.number(t.get("yaw"), f"{p}.yaw", "yaw", 0.0),
            )
        )
    for i, c in enumerate(r.sequence(data.get("components"), "components", "components")):
        p = f"components[{i}]"
        if r.mapping(c, p, COMPONENT_KEYS, "a component") is None:
            continue
        index["components"].append(i)
        product.components.append(
            Component(
                shape=r.shape(c.get("shape"), f"{p}.shape"),
                extract=r.extract(c.get("extract"), f"{p}.extract"),
                **_item_fields(r, c, p, "component"),
            )
        )
    for i, f in enumerate(r.sequence(data.get("fasteners"), "fasteners", "fasteners")):
        p = f"fasteners[{i}]"
        if r.mapping(f, p, FASTENER_KEYS, "a fastener") is None:
            continue
        index["fasteners"].append(i)
        product.fasteners.append(
            Fastener(
                fastens=_id_list(r, f, p, "fastens", "a fastened component id"),
                costs=r.costs(f.get("costs"), f"{p}.costs"),
                shape=r.shape(f.get("shape"), f"{p}.shape"),
                **_item_fields(r, f, p, "fastener"),
            )
        )
    for i, s in enumerate(r.sequence(data.get("subassemblies"), "subassemblies", "subassemblies")):
        p = f"subassemblies[{i}]"
        if r.mapping(s, p, SUBASSEMBLY_KEYS, "a subassembly") is None:
            continue
        index["subassemblies"].append(i)
        product.subassemblies.append(
            Subassembly(members=_id_list(r, s, p, "members", "a member id"), **_item_fields(r, s, p, "subassembly"))
        )
    for i, u in enumerate(r.sequence(data.get("unions"), "unions", "unions")):
        p = f"unions[{i}]"
        if r.mapping(u, p, UNION_KEYS, "a union") is None:
            continue
        between = r.sequence(u.get("between"), f"{p}.between", "between")
        if "between" not in u:
            r.problem(f"{p}.between", "between is missing (the two components of the union)")
        ends = tuple(
            r.string(x, f"{p}.between[{j}]", "a component id", default="") for j, x in enumerate(between)
        )
        kind = r.string(u.get("kind"), f"{p}.kind", "kind", default="contact")
        route = _read_route(r, u.get("route"), f"{p}.route")
        index["unions"].append(i)
        product.unions.append(Union(between=ends, kind=kind, costs=r.costs(u.get("costs"), f"{p}.costs"), route=route))

    product.robot = _read_robot(r, data.get("robot"))
    product.camera = _read_camera(r, data.get("camera"), base_dir)
    product.servo = _read_servo(r, data.get("servo"))
    pl = data.get("planner")
    if pl is not None and r.mapping(pl, "planner", PLANNER_KEYS, "planner settings") is not None:
        product.planner = PlannerSettings(
            initial_tool=r.string(pl.get("initial_tool"), "planner.initial_tool", "initial_tool", allow_none=True)
        )
    g = data.get("geometry")
    if g is not None and r.mapping(g, "geometry", GEOMETRY_KEYS, "geometry settings") is not None:
        t = r.number(g.get("tolerance"), "geometry.tolerance", "tolerance", 0.001)
        product.geometry = GeometrySettings(tolerance=t if t is not None else 0.001)
    return product, r.problems, index


def _read_route(r, route, path):
    """A closure's route: one label or a list of labels (SPEC §6); numbers become labels."""
    if route is None:
        return None
    def label(v, where):
        if isinstance(v, str):
            return v
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return str(v)
        r.problem(where, f"route must be a label or a list of labels, not {_type_name(v)}")
        return None
    if isinstance(route, list):
        labels = [label(v, f"{path}[{i}]") for i, v in enumerate(route)]
        if not labels:
            r.problem(path, "route must be a label or a non-empty list of labels")
            return None
        return None if any(x is None for x in labels) else labels
    return label(route, path)


def _item_fields(r, d, p, kind):
    """id, name (default: the id), pose and features of a component, fastener or subassembly."""
    item_id = r.string(d.get("id"), f"{p}.id", f"the {kind} id", default="")
    return {
        "id": item_id,
        "name": r.string(d.get("name"), f"{p}.name", "name", default=item_id) or item_id,
        "pose": r.pose(d.get("pose"), f"{p}.pose", "pose"),
        "features": r.features(d.get("features"), f"{p}.features"),
    }


def _id_list(r, d, p, key, what):
    """A list of ids (fastens, members), each entry checked to be text."""
    ids = d.get(key)
    if isinstance(ids, list) and set(map(type, ids)) <= {str}:
        return list(ids)
    return [
        r.string(x, f"{p}.{key}[{j}]", what, default="")
        for j, x in enumerate(r.sequence(d.get(key), f"{p}.{key}", key))
    ]


def _read_robot(r, value):
    robot = Robot()
    if value is None:
        return robot
    if not isinstance(value, dict):
        r.problem("robot", f"robot must be a mapping, not {_type_name(value)}")
        return robot
    rtype = value.get("type", ARM)
    if rtype == FREE_CAMERA:
        r.mapping(value, "robot", FREE_CAMERA_KEYS, "a free-camera robot")
        robot.type = FREE_CAMERA
        robot.start = r.pose(value.get("start"), "robot.start", "start pose")
        if value.get("start") is None:
            r.problem("robot.start", "a free camera needs a start pose {xyz, rpy}")
        return robot
    if rtype != ARM:
        r.problem("robot.type", f"robot type must be '{ARM}' or '{FREE_CAMERA}', not {rtype!r}")
    r.mapping(value, "robot", ARM_KEYS, "robot settings")
    robot.urdf = r.string(value.get("urdf"), "robot.urdf", "urdf", default="ur5")
    robot.tip_frame = r.string(value.get("tip_frame"), "robot.tip_frame", "tip_frame", default="tool0")
    home = r.vector(value.get("home"), "robot.home", "home", None, robot.home)
    robot.home = home if home is not None else robot.home
    if value.get("hand_eye") is not None:
        robot.hand_eye = r.pose(value.get("hand_eye"), "robot.hand_eye", "hand_eye") or robot.hand_eye
    return robot


def _read_camera(r, value, base_dir):
    camera = Camera()
    if value is None:
        return camera
    if isinstance(value, dict) and "calibration" in value:
        r.mapping(value, "camera", ("calibration",), "camera settings with a calibration file")
        name = r.string(value.get("calibration"), "camera.calibration", "calibration")
        if name is not None and not name.strip():
            r.problem("camera.calibration", "the calibration file name is empty")
        if not name or not name.strip():
            return camera
        from .calibration import read_calibration

        path = Path(base_dir or ".") / name
        try:
            loaded = read_calibration(path)
        except ValueError as exc:
            r.problem("camera.calibration", str(exc))
            return camera
        loaded.calibration = name
        return loaded
    if r.mapping(value, "camera", CAMERA_KEYS, "camera settings") is None:
        return camera
    for key in ("fx", "fy", "cx", "cy"):
        v = r.number(value.get(key), f"camera.{key}", key, getattr(camera, key))
        if v is not None:
            setattr(camera, key, v)
    for key in ("width", "height"):
        v = r.integer(value.get(key), f"camera.{key}", key, getattr(camera, key))
        if v is not None:
            setattr(camera, key, v)
    return camera


def _read_servo(r, value):
    servo = ServoSettings()
    if value is None or r.mapping(value, "servo", SERVO_KEYS, "servo settings") is None:
        return servo
    servo.enabled = r.boolean(value.get("enabled"), "servo.enabled", "enabled", True)
    servo.geometry = r.boolean(value.get("geometry"), "servo.geometry", "geometry", True)
    for key in ("gain", "dt", "tolerance", "k_r", "k_v", "weight"):
        v = r.number(value.get(key), f"servo.{key}", key, getattr(servo, key))
        if v is not None:
            setattr(servo, key, v)
    mi = r.integer(value.get("max_iterations"), "servo.max_iterations", "max_iterations", servo.max_iterations)
    if mi is not None:
        servo.max_iterations = mi
    servo.interaction = r.string(value.get("interaction"), "servo.interaction", "interaction", default="current")
    return servo


# --------------------------------------------------------------------------------------------
# Public loading API
# --------------------------------------------------------------------------------------------
def read_product(text, file=None, base_dir=None, checks=()):
    """Text → (Product or None, every problem located with file and line). Never raises.

    ``checks``: functions (product, base_dir) -> problems run when the product is otherwise
    valid (``core.loading`` passes the arm check, which needs the servo's robot loader).

    The garbage collector is paused while the node tree and the model are built: they
    are tens of thousands of new objects and no cycles, and its passes over them were
    half the time of a large load."""
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        return _read_product(text, file, base_dir, checks)
    finally:
        if gc_was_enabled:
            gc.enable()


def _read_product(text, file, base_dir, checks):
    try:
        data, problems, lines = _parse(text, file)
        if data is None and problems:
            return None, problems
        product, structural, index = product_from_data(data, file, base_dir)
        problems = problems + structural
        if product is not None:
            problems += validate_product(product, base_dir=base_dir, index=index)
            for check in checks if not problems else ():
                problems += check(product, base_dir)
        if problems:
            line_of_path = lines()
            problems = [p.located(file, line_of_path) for p in problems]
        return product, _unique(problems)
    except (RecursionError, MemoryError) as exc:  # pathological input: still a located problem
        return None, [Problem(f"the document cannot be read ({type(exc).__name__})", "", file)]
    except Exception as exc:  # noqa: BLE001 - the promise: a bad file is problems, never a traceback
        return None, [Problem(f"the document cannot be read ({type(exc).__name__}: {one_line(exc)})",
                              "", file)]


def _unique(problems):
    seen, out = set(), []
    for p in problems:
        key = (p.path, p.message)
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def product_from_text(text, source=None, base_dir=None, checks=()) -> Product:
    """Parse and validate; raise ProductError listing every problem."""
    if base_dir is None and source is not None:
        base_dir = str(Path(source).parent)
    product, problems = read_product(text, source, base_dir, checks)
    if problems or product is None:
        raise ProductError(problems or [Problem("no product in the document", "", source)])
    return product


def load_product(path, checks=()) -> Product:
    """Load and validate a product file; raise ProductError (with located problems) on failure."""
    path = Path(path)
    try:
        raw = files.read_bytes(path, MAX_FILE_BYTES, "product file")
    except files.InputFileError as exc:
        raise ProductError([Problem(str(exc), "", str(path))]) from None
    return product_from_text(raw, str(path), str(path.parent), checks)


def check_file(path, checks=()):
    """Every problem of a product file (empty list when it is valid)."""
    try:
        load_product(path, checks)
    except ProductError as exc:
        return exc.problems
    return []


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------
def _num(x):
    f = float(x)
    return int(f) if f.is_integer() and abs(f) < 1e15 else f


def _pose_dict(pose: Pose):
    return {"xyz": _Flow(_num(v) for v in pose.xyz), "rpy": _Flow(_num(v) for v in pose.rpy)}


class _Flow(list):
    """A list written in YAML flow style ([a, b, c])."""


class _FlowMap(dict):
    """A mapping written in YAML flow style ({a: 1})."""


def _dumper():
    """PyYAML's safe dumper writing ``_Flow``, ``_FlowMap`` and tuples in flow style. Made
    when a save needs it: reading a product does not import PyYAML."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    Dumper.add_representer(_Flow, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))
    Dumper.add_representer(_FlowMap, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v.items(),
                                                                     flow_style=True))
    Dumper.add_representer(tuple, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", list(v),
                                                                   flow_style=True))
    return Dumper


def _item_common(item, out):
    if item.name != item.id:
        out["name"] = item.name
    if item.pose is not None:
        out["pose"] = _FlowMap(_pose_dict(item.pose))
    if item.features is not None:
        out["features"] = [_Flow(_num(v) for v in p) for p in item.features]
    if getattr(item, "shape", None) is not None:
        out["shape"] = _shape_dict(item.shape)
    if getattr(item, "extract", None) is not None:
        out["extract"] = _FlowMap({k: _Flow(_num(v) for v in d) for k, d in item.extract.items()})
    return out


def _shape_dict(shape: Shape):
    if shape.kind == BOX:
        return _FlowMap({BOX: _Flow(_num(v) for v in shape.size)})
    if shape.kind == SPHERE:
        return _FlowMap({SPHERE: _num(shape.radius)})
    if shape.kind == CYLINDER:
        return _FlowMap({CYLINDER: _FlowMap({"radius": _num(shape.radius), "length": _num(shape.length)})})
    d = {MESH: shape.mesh}
    if shape.scale != 1.0:
        d["scale"] = _num(shape.scale)
    return _FlowMap(d)


def product_to_dict(product: Product) -> dict:
    """The product as plain data in file order, defaults left out, ready for YAML."""
    doc = {"format": FORMAT, "name": product.name}
    tools = []
    for t in product.tools:
        d = {"id": t.id}
        if t.name != t.id:
            d["name"] = t.name
        if t.change_cost != 0.0:
            d["change_cost"] = _num(t.change_cost)
        if t.standoff != 0.3:
            d["standoff"] = _num(t.standoff)
        if t.yaw != 0.0:
            d["yaw"] = _num(t.yaw)
        tools.append(_FlowMap(d))
    doc["tools"] = tools
    doc["components"] = [_item_common(c, {"id": c.id}) for c in product.components]
    if product.fasteners:
        fs = []
        for f in product.fasteners:
            d = {"id": f.id}
            if f.name != f.id:
                d["name"] = f.name
            d["fastens"] = _Flow(f.fastens)
            d["costs"] = _FlowMap({k: _num(v) for k, v in f.costs.items()})
            if f.pose is not None:
                d["pose"] = _FlowMap(_pose_dict(f.pose))
            if f.features is not None:
                d["features"] = [_Flow(_num(v) for v in p) for p in f.features]
            if f.shape is not None:
                d["shape"] = _shape_dict(f.shape)
            fs.append(d)
        doc["fasteners"] = fs
    if product.subassemblies:
        doc["subassemblies"] = [
            _item_common(s, {"id": s.id, "members": _Flow(s.members)}) for s in product.subassemblies
        ]
    if product.unions:
        us = []
        for u in product.unions:
            d = {"between": _Flow(u.between), "kind": u.kind}
            if u.route is not None:
                d["route"] = _Flow(u.route) if isinstance(u.route, (list, tuple)) else u.route
            d["costs"] = _FlowMap({k: _num(v) for k, v in u.costs.items()})
            us.append(_FlowMap(d))
        doc["unions"] = us
    default = Product()
    sections = product.explicit_sections
    robot = product.robot
    if "robot" in sections or robot != default.robot:
        if robot.type == FREE_CAMERA:
            doc["robot"] = {"type": FREE_CAMERA, "start": _FlowMap(_pose_dict(robot.start or Pose()))}
        else:
            doc["robot"] = {
                "urdf": robot.urdf,
                "tip_frame": robot.tip_frame,
                "home": _Flow(_num(v) for v in robot.home),
                "hand_eye": _FlowMap(_pose_dict(robot.hand_eye)),
            }
    cam = product.camera
    if "camera" in sections or cam != default.camera:
        if cam.calibration:
            doc["camera"] = _FlowMap({"calibration": cam.calibration})
        else:
            doc["camera"] = _FlowMap(
                {"fx": _num(cam.fx), "fy": _num(cam.fy), "cx": _num(cam.cx), "cy": _num(cam.cy),
                 "width": int(cam.width), "height": int(cam.height)}
            )
    servo = product.servo
    if "servo" in sections or servo != default.servo:
        doc["servo"] = {
            "enabled": servo.enabled, "gain": _num(servo.gain), "dt": _num(servo.dt),
            "max_iterations": int(servo.max_iterations), "tolerance": _num(servo.tolerance),
            "interaction": servo.interaction, "k_r": _num(servo.k_r), "k_v": _num(servo.k_v),
            "weight": _num(servo.weight),
        }
        if not servo.geometry:
            doc["servo"]["geometry"] = False
    if "planner" in sections or product.planner != default.planner:
        doc["planner"] = {"initial_tool": product.planner.initial_tool}
    if "geometry" in sections or product.geometry != default.geometry:
        doc["geometry"] = {"tolerance": _num(product.geometry.tolerance)}
    return doc


def dump_product_text(product: Product) -> str:
    return _dump_block(product_to_dict(product))


def atomic_write_text(path, text: str) -> None:
    """Write text to path safely (``files.write_text``: atomic for regular files, a symlink
    followed, the mode kept; a device or FIFO written directly). Raises OSError."""
    files.write_text(path, text)


def _dump_block(value) -> str:
    """A value in the fresh dump's style (a whole product, or the entries the minimal-diff
    writer adds)."""
    import yaml

    return yaml.dump(value, Dumper=_dumper(), sort_keys=False, allow_unicode=True, width=100,
                     default_flow_style=False)


def _form_of(text, base_dir=None, unknown=None):
    """(``product_to_dict`` of what ``text`` reads as, its node tree), or (None, None) when
    it does not read as a product whose every list entry became a model object (the
    writer then dumps afresh). ``unknown`` (a list) receives the paths of keys the product
    does not know (a misspelt key): a save keeps them as the user wrote them (they stay
    problems of the file, located, until the user fixes them)."""
    from . import yamlnodes

    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        root, problems = yamlnodes.compose(text)
        if root is None:
            return None, None
        data, problems = yamlnodes.plain_data(root)
        if not isinstance(data, dict) or problems:
            return None, None
        product, structural, index = product_from_data(data, None, base_dir)
        if product is None:
            return None, None
        if unknown is not None:
            unknown += [p.path for p in structural if p.message.startswith("unknown key '")]
        for section, kept in index.items():
            entries = data.get(section)
            if len(kept) != (len(entries) if isinstance(entries, list) else 0):
                return None, None
        return product_to_dict(product), root
    except Exception:  # noqa: BLE001 - any doubt: a fresh dump
        return None, None
    finally:
        if gc_was_enabled:
            gc.enable()


def product_text(product: Product, base: str = None, base_dir=None) -> str:
    """The text to save: ``base`` (the file as it is on disk) edited where the product
    differs from what it reads as (``yamlpatch``: comments, key order, flow style and number
    spelling kept), checked to read back as the product; else a fresh dump. The garbage
    collector is paused meanwhile, as for a load."""
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        return _product_text(product, base, base_dir)
    finally:
        if gc_was_enabled:
            gc.enable()


def _product_text(product, base, base_dir):
    if base is not None:
        unknown = []
        old, root = _form_of(base, base_dir, unknown)
        if old is not None:
            new = product_to_dict(product)
            if old == new:
                return base
            from . import yamlpatch

            patched = yamlpatch.patch_text(base, root, old, new, _dump_block)
            if patched is not None:
                text, structural = patched
                again = []
                if not structural or (_form_of(text, base_dir, again)[0] == new and again == unknown):
                    return text
    return dump_product_text(product)


def _base_text(path, product):
    """(text, folder) of the file a save edits: the target if it is a product file on disk,
    else the file the product was loaded from; (None, None) when neither can be read."""
    for candidate in (path, getattr(product, "source", None)):
        if not candidate:
            continue
        try:
            real = files.resolve_target(candidate)
            return files.read_bytes(real, MAX_FILE_BYTES).decode("utf-8"), str(Path(real).parent)
        except (ValueError, OSError):
            continue
    return None, None


def save_product(product: Product, path, keep_layout: bool = True) -> None:
    """Save safely (``files.write_text``: atomic, symlink followed, mode kept) as an edit of
    the file on disk (``product_text``; ``keep_layout=False``: a fresh dump). Raises
    ProductError (the file untouched) when it cannot be written."""
    base, base_dir = _base_text(path, product) if keep_layout else (None, None)
    text = product_text(product, base, base_dir)
    try:
        atomic_write_text(path, text)
    except OSError as exc:
        why = getattr(exc, "why", None) or exc.strerror or str(exc)
        raise ProductError([Problem(f"cannot write the file: {why}", "", str(path))]) from None
