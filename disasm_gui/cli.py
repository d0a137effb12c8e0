"""The ``disasm`` command line (SPEC §4). Every command calls the same core functions as the GUI.

Exit codes: 0 done; 2 bad usage or invalid product; 3 target unreachable.
Each subcommand is a function ``cmd_<name>(args) -> int`` with its parser block in
``build_parser``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__
from .core.product.problems import ProductError
from .core.loading import load_product

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_UNREACHABLE = 3


class UsageError(Exception):
    """Bad command-line input found after parsing (an unknown item id, an unwritable file)."""


# --------------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------------
def load_or_report(path):
    """Load a product, or print its problems (one a line) on stderr and return None."""
    try:
        return load_product(path)
    except ProductError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return None


def write_json(doc, dest) -> None:
    """Write a JSON document to a file path (atomically) or to stdout for '-'."""
    text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
    if dest == "-":
        sys.stdout.write(text)
        return
    from .core.product.productfile import atomic_write_text

    try:
        atomic_write_text(dest, text)
    except OSError as exc:
        raise UsageError(f"cannot write '{dest}': {exc.strerror or exc}") from None


def report(doc, text: str, dest) -> None:
    """A result: its JSON alone on stdout for ``--json -``; else the readable text, and the
    JSON written to the file ``dest`` when one is given."""
    if dest == "-":
        write_json(doc, "-")
        return
    print(text)
    if dest:
        write_json(doc, dest)
        print(f"wrote {dest}")


def servo_table_for(product, enabled=True, state=None, pairs=None):
    """The servo cost table for ``pairs`` (default: every pair planning can need), or {}
    when the servo is off for this run. A robot or camera that cannot be set up (a tip
    frame the URDF lacks, a home of the wrong length) is a usage error, not a traceback."""
    if not enabled or not product.servo.enabled:
        return {}
    from .core.servo.costs import servo_cost_table
    from .core.servo.tasks import ServoInputError

    try:
        return servo_cost_table(product, pairs=pairs, state=state)
    except ServoInputError as exc:
        raise UsageError(f"{product.source or product.name}: {exc}") from None


# --------------------------------------------------------------------------------------------
# validate
# --------------------------------------------------------------------------------------------
def cmd_validate(args) -> int:
    from .core.loading import check_file

    status = EXIT_OK
    for path in args.files:
        problems = check_file(path)
        if problems:
            status = EXIT_USAGE
            for p in problems:
                print(p)
        else:
            product = load_product(path)
            print(
                f"{path}: valid ({len(product.components)} components, {len(product.fasteners)} fasteners, "
                f"{len(product.subassemblies)} subassemblies, {len(product.unions)} unions, "
                f"{len(product.tools)} tools)"
            )
    return status


# --------------------------------------------------------------------------------------------
# matrices
# --------------------------------------------------------------------------------------------
def cmd_matrices(args) -> int:
    from .core.product import matrices as mxmod

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    mx = mxmod.compute_matrices(product, servo_table_for(product, not args.no_servo))
    if args.format == "json":
        doc = mxmod.matrices_to_json(mx)
        if args.out:
            out = _out_dir(args.out)
            write_json(doc, str(out / "matrices.json"))
            print(f"wrote {out / 'matrices.json'}")
        else:
            write_json(doc, "-")
        return EXIT_OK
    if args.format == "csv":
        if args.out:
            out = _out_dir(args.out)
            from .core.product.productfile import atomic_write_text

            for name, _ in mx.named():
                target = out / mxmod.csv_file_name(name)
                atomic_write_text(target, mxmod.matrix_csv(mx, name))
                print(f"wrote {target}")
        else:
            for name, _ in mx.named():
                sys.stdout.write(f"# {name}\n{mxmod.matrix_csv(mx, name)}\n")
        return EXIT_OK
    text = "\n".join(mxmod.matrix_text(mx, name) for name, _ in mx.named())
    if args.out:
        out = _out_dir(args.out)
        from .core.product.productfile import atomic_write_text

        atomic_write_text(out / "matrices.txt", text)
        print(f"wrote {out / 'matrices.txt'}")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _out_dir(path) -> Path:
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder '{out}': {exc.strerror or exc}") from None
    return out


# --------------------------------------------------------------------------------------------
# plan
# --------------------------------------------------------------------------------------------
def plan_servo_table(product, target, exclude_tools=(), exclude_items=(), enabled=True):
    """The servo costs a plan for ``target`` can use: None when the servo is off (--no-servo
    or servo.enabled false), else {(item, tool): cost} for the pairs planning needs."""
    if not enabled or not product.servo.enabled:
        return None
    from .core.planning.planner import relevant_pairs

    pairs = relevant_pairs(product, target, exclude_tools, exclude_items)
    return servo_table_for(product, pairs=pairs)


def cmd_plan(args) -> int:
    from .core.planning.paper_planner import plan_paper
    from .core.planning.plan import PlanStateError, load_state, plan_to_json, plan_to_text
    from .core.planning.planner import plan_optimal
    from .core.planning.rules import PlanningError, UnreachableTarget

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    if args.time_limit is not None and not args.time_limit > 0:
        raise UsageError(f"--time-limit must be a positive number of seconds, not {args.time_limit}")
    try:
        start = load_state(args.start) if args.start else None
        servo = plan_servo_table(product, args.target, args.exclude_tool, args.exclude_item,
                                 enabled=not args.no_servo)
        if args.planner == "paper":
            plan = plan_paper(product, args.target, servo, start, args.exclude_tool, args.exclude_item)
        else:
            plan = plan_optimal(product, args.target, servo, start, args.exclude_tool,
                                args.exclude_item, time_limit=args.time_limit)
    except (PlanningError, PlanStateError) as exc:
        raise UsageError(str(exc)) from None
    except UnreachableTarget as exc:
        print(f"disasm: target {exc.target} is unreachable:", file=sys.stderr)
        for reason in exc.reasons:
            print(f"  {reason}", file=sys.stderr)
        return EXIT_UNREACHABLE
    report(plan_to_json(plan), plan_to_text(plan), args.json)
    if not plan.feasible:
        for reason in plan.reasons:
            print(f"disasm: warning: plan not feasible: {reason}", file=sys.stderr)
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# servo, costs
# --------------------------------------------------------------------------------------------
def cmd_servo(args) -> int:
    from .core.servo import servo as sv
    from .core.servo import tasks as servo_tasks

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    try:
        task = servo_tasks.make_task(product, args.item, args.tool)
    except servo_tasks.ServoInputError as exc:
        raise UsageError(str(exc)) from None
    traj = sv.run_servo(task)
    cost = sv.servo_cost(traj, product.servo)
    report(sv.trajectory_to_json(traj, cost), sv.summary_text(traj, cost), args.json)
    return EXIT_OK


def cmd_costs(args) -> int:
    from .core.servo import costs
    from .core.servo.tasks import ServoInputError

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    try:
        run = costs.run_all(product)
    except ServoInputError as exc:
        raise UsageError(str(exc)) from None
    report(costs.costs_to_json(run), costs.costs_text(run), args.json)
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# infer (SPEC §6)
# --------------------------------------------------------------------------------------------
def _positive_length(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a length > 0 (m), not {text}")
    return v


def rebase_meshes(product, old_dir, new_dir):
    """Mesh paths rewritten relative to ``new_dir`` (a product saved elsewhere keeps its meshes)."""
    import os

    old_dir, new_dir = Path(old_dir).resolve(), Path(new_dir).resolve()
    if old_dir == new_dir:
        return
    for it in list(product.components) + list(product.fasteners):
        if it.shape is not None and it.shape.kind == "mesh" and not Path(it.shape.mesh).is_absolute():
            it.shape.mesh = Path(os.path.relpath(old_dir / it.shape.mesh, new_dir)).as_posix()


def cmd_infer(args) -> int:
    from .core.geometry import inference
    from .core.geometry.meshes import MeshError
    from .core.product.productfile import save_product

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    try:
        result = inference.infer(product, tolerance=args.tolerance)
    except (MeshError, ValueError) as exc:  # validation reports these first; belt and braces
        raise UsageError(f"{args.file}: {exc}") from None
    report(inference.to_json(product, result, args.file), inference.report_text(product, result), args.json)
    if args.write:
        merged = inference.apply(product, result)
        rebase_meshes(merged, Path(args.file).parent, Path(args.write).parent)
        save_product(merged, args.write)
        uncosted = inference.uncosted_unions(merged)
        out = sys.stderr if args.json == "-" else sys.stdout
        print(f"wrote {args.write}" + (f" ({len(uncosted)} unions without costs: give them before planning)"
                                        if uncosted else ""), file=out)
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# import (SPEC §6)
# --------------------------------------------------------------------------------------------
def _tool_cost(text):
    tool, sep, cost = text.partition("=")
    try:
        value = float(cost)
    except ValueError:
        value = float("nan")
    if not sep or not tool or not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected TOOL=COST with a cost > 0, not {text!r}")
    return tool, value


def cmd_import(args) -> int:
    from .core.geometry import importing, inference
    from .core.loading import check_file
    from .core.product.productfile import save_product

    src = Path(args.assembly)
    out = Path(args.out) if args.out else Path.cwd() / (src.stem + ".yaml")
    if out.exists() and not args.force:
        raise UsageError(f"{out} exists: give another --out, or --force to replace it")
    words = tuple(w.strip() for w in args.fastener_words.split(",") if w.strip()) if args.fastener_words is not None \
        else importing.FASTENER_WORDS
    costs = dict(args.cost) if args.cost else None
    try:
        product, result = importing.import_assembly(src, out, words, args.up, costs, args.tolerance)
    except importing.AssemblyError as exc:
        raise UsageError(str(exc)) from None
    save_product(product, out)
    problems = check_file(out)
    print(f"wrote {out}: {len(product.components)} components, {len(product.fasteners)} fasteners, "
          f"{len(product.subassemblies)} subassemblies, {len(product.unions)} unions "
          f"(meshes in {out.parent / 'meshes'})")
    if result.overlaps:
        print(f"{len(result.overlaps)} pairs of parts overlap at rest by more than the tolerance: "
              + ", ".join(f"{a}/{b}" for a, b, _ in result.overlaps[:5]) + (" ..." if len(result.overlaps) > 5 else ""))
    uncosted = inference.uncosted_unions(product)
    if uncosted or any(not f.costs for f in product.fasteners):
        print("next: give tools and costs (in the app, or again with --cost TOOL=COST), then plan")
    for p in problems:
        print(p, file=sys.stderr)
    return EXIT_USAGE if problems else EXIT_OK


# --------------------------------------------------------------------------------------------
# Parser and entry point
# --------------------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message):  # exit 2 with a one-line message, as argparse does, plus a hint
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="disasm", description="Disassembly planning with visual-servoing costs.")
    parser.add_argument("--version", action="version", version=f"disasm {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("validate", help="check product files; print each problem on its own line")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("matrices", help="the SPEC §2 matrices of a product")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("text", "csv", "json"), default="text")
    p.add_argument("--out", metavar="DIR", help="write files into DIR instead of printing")
    p.add_argument("--no-servo", action="store_true", help="base costs only in C^t and C_fasteners")
    p.set_defaults(func=cmd_matrices)

    p = sub.add_parser("plan", help="a disassembly plan for one target (SPEC §2)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--target", required=True, metavar="ID", help="the component or subassembly to get out")
    p.add_argument("--planner", choices=("optimal", "paper"), default="optimal")
    p.add_argument("--no-servo", action="store_true", help="servo costs 0 (base costs only)")
    p.add_argument("--json", metavar="OUT", help="write the plan JSON to OUT, or '-' for stdout")
    p.add_argument("--time-limit", type=float, default=10.0, metavar="S",
                   help="optimal planner: return the best plan so far after S seconds (default 10)")
    p.add_argument("--from", dest="start", metavar="STATE.json",
                   help="start from this state (extracted, removed, tool) instead of the beginning")
    p.add_argument("--exclude-tool", action="append", default=[], metavar="ID",
                   help="do not use this tool (repeatable)")
    p.add_argument("--exclude-item", action="append", default=[], metavar="ID",
                   help="never unfasten/remove this fastener, component or subassembly (repeatable)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("servo", help="one visual-servoing trajectory and its cost (SPEC §3)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--item", required=True, metavar="ID", help="the component, fastener or subassembly to reach")
    p.add_argument("--tool", required=True, metavar="ID", help="the tool (its standoff and yaw shape the goal)")
    p.add_argument("--json", metavar="OUT", help="write the trajectory JSON to OUT, or '-' for stdout")
    p.set_defaults(func=cmd_servo)

    p = sub.add_parser("costs", help="every servo trajectory of the product, batched")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", metavar="OUT", help="write the costs JSON to OUT, or '-' for stdout")
    p.set_defaults(func=cmd_costs)

    p = sub.add_parser("infer", help="unions suggested by the shapes (SPEC §6)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--tolerance", type=_positive_length, metavar="T",
                   help="contact tolerance in m (default: the product's geometry.tolerance)")
    p.add_argument("--json", metavar="OUT", help="write the inference JSON to OUT, or '-' for stdout")
    p.add_argument("--write", metavar="OUT.yaml",
                   help="write the product with the suggestions added (nothing deleted; new unions without costs)")
    p.set_defaults(func=cmd_infer)

    p = sub.add_parser("import", help="a product from a CAD or mesh assembly (glTF/GLB, 3MF, OBJ, STL/PLY folder, STEP)")
    p.add_argument("assembly", metavar="ASSEMBLY", help="an assembly file, or a folder with one mesh file per part")
    p.add_argument("--out", metavar="PRODUCT.yaml", help="the product to write (default: ./<assembly name>.yaml); "
                   "meshes go to meshes/ beside it")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.add_argument("--fastener-words", metavar="W1,W2", default=None,
                   help="parts whose names hold one of these become fasteners (default: screw,bolt,nut,rivet,clip,pin)")
    p.add_argument("--up", choices=("y", "z"), default=None,
                   help="the file's up axis (default: y for glTF as its specification says, z otherwise)")
    p.add_argument("--cost", type=_tool_cost, action="append", metavar="TOOL=COST",
                   help="create TOOL and give every inferred union and every fastener this base cost (repeatable); "
                        "without it unions and fasteners have no costs yet")
    p.add_argument("--tolerance", type=_positive_length, metavar="T", help="contact tolerance (m), default 0.001")
    p.set_defaults(func=cmd_import)

    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as exc:
        print(f"disasm: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ProductError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("disasm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
