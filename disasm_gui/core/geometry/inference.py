"""Union inference from the shapes, exactly as SPEC §6 words it.

Among the components with a shape and a pose (T = ``geometry.tolerance``):

- contact(a, b) when distance(a, b) <= T;
- a blocks b along d (d a world direction of b's ``extract``) when some s in (0, S] gives
  penetration(b moved by s·d, a) > T, S taking b's bounding box clear of the bounding box
  of every shape;
- b with a direction blocked by nothing gets no closure; otherwise every a blocking b along
  every direction closes b without route, every other blocker closes b with ``route`` the
  labels of the directions along which it blocks b;
- a fastener with a shape fastens every component at distance <= T from it;
- two components overlapping by more than T at rest are reported.

How "some s in (0, S]" is decided exactly, with no sampling step to miss a thin part: for
two convex solids the signed distance (Coal's ``distance``: negative = minus the
penetration depth) of b translated by s·d is a convex function of s (it is the signed
distance from the point s·d to a convex set, the Minkowski difference). Its least value on
an interval is found by golden-section search, to 1e-10 m in s (so to 1e-10 m in value:
the function is 1-Lipschitz), and the search stops as soon as a value below -T is seen.
The interval is first cut to the s where the two bounding boxes overlap by more than T on
every axis (outside it the penetration is <= T, since a translation of that overlap along
that axis separates the boxes). Items made of several convex bodies (mesh files) are
searched body pair by body pair (see ``shapes``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..product.model import CLOSURE, CONTACT, Union
from .shapes import ItemGeometry, item_geometries, signed_distance

FORMAT = "disasm-inference/1"
S_TOLERANCE = 1e-10
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass
class Closure:
    closer: str
    closed: str
    routes: object = None  # None (no route) or a list of labels


@dataclass
class Inference:
    tolerance: float
    components: list  # ids of the components with shapes, file order
    contacts: list = field(default_factory=list)  # (a, b, distance)
    closures: list = field(default_factory=list)  # Closure
    fastens: dict = field(default_factory=dict)  # fastener id -> [component ids]
    free: dict = field(default_factory=dict)  # component id -> [labels blocked by nothing]
    blockers: dict = field(default_factory=dict)  # component id -> {label: [blocker ids]}
    overlaps: list = field(default_factory=list)  # (a, b, penetration)

    def unions(self) -> list:
        """The inferred unions (contacts, then closures), without costs."""
        out = [Union((a, b), CONTACT) for a, b, _ in self.contacts]
        for c in self.closures:
            route = None if c.routes is None else (c.routes[0] if len(c.routes) == 1 else list(c.routes))
            out.append(Union((c.closer, c.closed), CLOSURE, {}, route))
        return out


# --------------------------------------------------------------------------------------------
# The SPEC §6 relations
# --------------------------------------------------------------------------------------------
def _boxes_gap(a: ItemGeometry, b: ItemGeometry) -> float:
    """Distance between the two bounding boxes: a lower bound of distance(a, b)."""
    gap = np.maximum(0.0, np.maximum(a.lo - b.hi, b.lo - a.hi))
    return float(np.linalg.norm(gap))


def _overlap_interval(a: ItemGeometry, b: ItemGeometry, d, T, S):
    """The s in [0, S] where b's box moved by s·d overlaps a's box by more than T on every
    axis, as (lo, hi), or None."""
    lo, hi = 0.0, S
    for i in range(3):
        # overlap_i(s) = min(a.hi - (b.lo + s d), (b.hi + s d) - a.lo) > T
        # <=> b.lo + s d < a.hi - T  and  b.hi + s d > a.lo + T
        p, q = a.hi[i] - T - b.lo[i], a.lo[i] + T - b.hi[i]  # need s d < p and s d > q
        di = d[i]
        if abs(di) < 1e-15:
            if not (0.0 < p and 0.0 > q):
                return None
            continue
        s1, s2 = (q / di, p / di) if di > 0 else (p / di, q / di)
        lo, hi = max(lo, s1), min(hi, s2)
        if lo > hi:
            return None
    return lo, hi


def _min_on(f, lo, hi, stop):
    """Least value of a convex f on [lo, hi] (golden section); stops early below ``stop``."""
    fa, fb = f(lo), f(hi)
    best = min(fa, fb)
    if best < stop:
        return best
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    while True:
        best = min(best, f1, f2)
        if best < stop or hi - lo < S_TOLERANCE:
            return best
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - GOLDEN * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + GOLDEN * (hi - lo)
            f2 = f(x2)


def blocks(a: ItemGeometry, b: ItemGeometry, d, T: float, S: float) -> bool:
    """SPEC §6: a blocks b along the world unit direction d."""
    d = np.asarray(d, dtype=float)
    window = _overlap_interval(a, b, d, T, S)
    if window is None:
        return False
    lo, hi = window
    for pa in a.pieces:
        for pb in b.pieces:
            one_a = ItemGeometry(a.id, pa, a.matrix, a.lo, a.hi, a.kind, (pa,), a.tf)
            one_b = ItemGeometry(b.id, pb, b.matrix, b.lo, b.hi, b.kind, (pb,), b.tf)
            if _min_on(lambda s: signed_distance(one_a, one_b, s * d), lo, hi, -T) < -T:
                return True
    return False


def clearing_length(b: ItemGeometry, d, lo, hi) -> float:
    """S: the length along d that takes b's box clear of the box [lo, hi] of every shape."""
    best = math.inf
    for i in range(3):
        if d[i] > 1e-15:
            best = min(best, (hi[i] - b.lo[i]) / d[i])
        elif d[i] < -1e-15:
            best = min(best, (lo[i] - b.hi[i]) / d[i])
    return max(0.0, best)


def infer(product, tolerance=None, base_dir=None, state=None) -> Inference:
    """The SPEC §6 inference for a product. Raises MeshError/ValueError for a bad shape
    (validation reports those first). ``state`` (a TaskState) gets the progress, one step
    per component, and can cancel (``progress.Cancelled``)."""
    T = float(product.geometry.tolerance if tolerance is None else tolerance)
    geoms = item_geometries(product, base_dir)
    comps = [geoms[c.id] for c in product.components if c.id in geoms]
    fasts = [geoms[f.id] for f in product.fasteners if f.id in geoms]
    result = Inference(T, [g.id for g in comps])
    if not geoms:
        return result
    all_lo = np.min([g.lo for g in geoms.values()], axis=0)
    all_hi = np.max([g.hi for g in geoms.values()], axis=0)

    for i, a in enumerate(comps):
        for b in comps[i + 1:]:
            if _boxes_gap(a, b) > T:
                continue
            sd = signed_distance(a, b)
            if sd <= T:
                result.contacts.append((a.id, b.id, max(0.0, sd)))
            if -sd > T:
                result.overlaps.append((a.id, b.id, -sd))

    for f in fasts:
        result.fastens[f.id] = [c.id for c in comps if _boxes_gap(f, c) <= T and signed_distance(f, c) <= T]

    for n, b in enumerate(comps):
        item = product.component(b.id)
        R = b.matrix[:3, :3]
        labels = list(item.extract_directions().items())
        blocked = {}
        for label, d_item in labels:
            d = R @ d_item
            S = clearing_length(b, d, all_lo, all_hi)
            blocked[label] = [a.id for a in comps if a is not b and blocks(a, b, d, T, S)]
        result.blockers[b.id] = blocked
        result.free[b.id] = [label for label, _ in labels if not blocked[label]]
        if state is not None:
            state.check()
            state.progress((n + 1) / len(comps), f"blocking of {b.id} ({n + 1}/{len(comps)})")
        if result.free[b.id] or not labels:
            continue
        order = [a.id for a in comps if any(a.id in ids for ids in blocked.values())]
        for a_id in order:
            along = [label for label, _ in labels if a_id in blocked[label]]
            routes = None if len(along) == len(labels) else along
            result.closures.append(Closure(a_id, b.id, routes))
    return result


# --------------------------------------------------------------------------------------------
# Comparing with the file, and applying the suggestions
# --------------------------------------------------------------------------------------------
def union_key(u: Union):
    return (u.kind, u.a, u.b) if u.kind == CLOSURE else (u.kind,) + tuple(sorted(u.between))


def differences(product, result: Inference) -> dict:
    """What the inference suggests that the file lacks, and what the file has that the
    shapes do not show (only where every component involved has a shape)."""
    shaped = set(result.components)
    have = {union_key(u): (i, u) for i, u in enumerate(product.unions) if len(u.between) == 2}
    inferred = {union_key(u): u for u in result.unions()}
    new = [u for k, u in inferred.items() if k not in have]
    not_inferred = [
        (i, u) for k, (i, u) in have.items()
        if k not in inferred and all(c in shaped for c in u.between)
    ]
    routes = []
    for k, u in inferred.items():
        if k in have and u.kind == CLOSURE:
            mine = have[k][1]
            if set(mine.route_labels()) != set(u.route_labels()):
                routes.append((have[k][0], mine, u))
    new_fastens, fastens_not_inferred = {}, {}
    for f in product.fasteners:
        if f.id not in result.fastens:
            continue
        found = result.fastens[f.id]
        extra = [c for c in found if c not in f.fastens]
        missing = [c for c in f.fastens if c in shaped and c not in found]
        if extra:
            new_fastens[f.id] = extra
        if missing:
            fastens_not_inferred[f.id] = missing
    return {
        "new_unions": new,
        "unions_not_inferred": not_inferred,
        "route_differs": routes,
        "new_fastens": new_fastens,
        "fastens_not_inferred": fastens_not_inferred,
    }


def apply(product, result: Inference):
    """A copy of the product with the suggestions added: new unions (no costs) after the
    file's, new fastened components after each fastener's own. Nothing is deleted; a union
    the file already has keeps its costs and route."""
    out = product.copy()
    diff = differences(product, result)
    for u in diff["new_unions"]:
        out.unions.append(Union(tuple(u.between), u.kind, {}, u.route))
    for f in out.fasteners:
        for c in diff["new_fastens"].get(f.id, []):
            f.fastens.append(c)
    return out


def uncosted_unions(product) -> list:
    """Indices of the unions that have no costs yet (SPEC §6: a new union has no costs until
    the user gives them; planning cannot separate them)."""
    return [i for i, u in enumerate(product.unions) if not u.costs]


def _union_dict(u: Union) -> dict:
    d = {"between": list(u.between), "kind": u.kind}
    if u.kind == CLOSURE:
        d["route"] = list(u.route_labels()) or None
    return d


def to_json(product, result: Inference, file=None) -> dict:
    """The ``disasm-inference/1`` document."""
    diff = differences(product, result)
    return {
        "format": FORMAT,
        "product": product.name,
        "file": file,
        "tolerance": result.tolerance,
        "components": list(result.components),
        "contacts": [{"pair": [a, b], "distance": d} for a, b, d in result.contacts],
        "closures": [
            {"closer": c.closer, "closed": c.closed, "routes": None if c.routes is None else list(c.routes)}
            for c in result.closures
        ],
        "fastens": [{"fastener": f, "components": list(cs)} for f, cs in result.fastens.items()],
        "free": [{"component": c, "directions": list(labels)} for c, labels in result.free.items()],
        "blockers": [
            {"component": c, "direction": label, "blockers": list(ids)}
            for c, per in result.blockers.items() for label, ids in per.items()
        ],
        "overlaps": [{"pair": [a, b], "penetration": p} for a, b, p in result.overlaps],
        "differences": {
            "new_unions": [_union_dict(u) for u in diff["new_unions"]],
            "unions_not_inferred": [dict(_union_dict(u), index=i) for i, u in diff["unions_not_inferred"]],
            "route_differs": [
                dict(_union_dict(mine), index=i, inferred_route=list(u.route_labels()) or None)
                for i, mine, u in diff["route_differs"]
            ],
            "new_fastens": [{"fastener": f, "components": cs} for f, cs in diff["new_fastens"].items()],
            "fastens_not_inferred": [{"fastener": f, "components": cs} for f, cs in diff["fastens_not_inferred"].items()],
        },
    }


def report_text(product, result: Inference) -> str:
    """A plain-text summary for the terminal."""
    diff = differences(product, result)
    lines = [f"{product.name}: {len(result.components)} components with shapes, tolerance {result.tolerance:g} m"]
    lines.append(f"contacts ({len(result.contacts)}):")
    lines += [f"  {a} – {b}  (distance {d:.4g} m)" for a, b, d in result.contacts]
    lines.append(f"closures ({len(result.closures)}):")
    lines += [f"  {c.closer} → {c.closed}" + (f"  route {', '.join(c.routes)}" if c.routes else "")
              for c in result.closures]
    lines.append("fastens:")
    lines += [f"  {f}: {', '.join(cs) or '(nothing within tolerance)'}" for f, cs in result.fastens.items()]
    lines.append("free directions:")
    lines += [f"  {c}: {', '.join(labels) or '(none: closed)'}" for c, labels in result.free.items()]
    if result.overlaps:
        lines.append(f"overlaps at rest deeper than the tolerance ({len(result.overlaps)}): the model is wrong there")
        lines += [f"  {a} and {b} overlap by {p:.4g} m" for a, b, p in result.overlaps]
    n = sum(len(v) for v in diff.values())
    lines.append("differences from the file:" if n else "differences from the file: none")
    lines += [f"  new: {u.label()}" for u in diff["new_unions"]]
    lines += [f"  unions[{i}] not inferred: {u.label()}" for i, u in diff["unions_not_inferred"]]
    lines += [f"  unions[{i}] route {list(m.route_labels())} in the file, inferred {list(u.route_labels())}"
              for i, m, u in diff["route_differs"]]
    lines += [f"  {f} also fastens: {', '.join(cs)}" for f, cs in diff["new_fastens"].items()]
    lines += [f"  {f} fastens in the file but not within tolerance: {', '.join(cs)}"
              for f, cs in diff["fastens_not_inferred"].items()]
    return "\n".join(lines)
