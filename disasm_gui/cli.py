"""The ``disasm`` command line (SPEC §4). Every command calls the same core functions as the GUI.

Exit codes: 0 done; 2 bad usage or invalid product; 3 target unreachable.
Each subcommand is a function ``cmd_<name>(args) -> int`` with its parser block in
``build_parser``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .core.interrupts import caused_by_interrupt, forget_handled_interrupt, held as interrupts_held

# What a command needs is imported inside it (``disasm validate`` must not pay for numpy,
# OpenCV or Pinocchio), and ``main`` runs every import under its KeyboardInterrupt guard.

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_UNREACHABLE = 3


class UsageError(Exception):
    """Bad command-line input found after parsing (an unknown item id, an unwritable file)."""


def load_product(path):
    from .core.loading import load_product as load

    return load(path)


def plural(n: int, one: str, many: str = None) -> str:
    """'1 fastener', '2 fasteners', '1 subassembly', '3 subassemblies'."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def did_you_mean(name, known) -> str:
    """' (did you mean 'ram1'?)' for the nearest known id (ties: each, in file order), or ''."""
    import difflib

    known = [str(k) for k in known]
    close = difflib.get_close_matches(str(name), known, n=5, cutoff=0.6)
    if not close:
        return ""
    ratio = {k: difflib.SequenceMatcher(None, str(name), k).ratio() for k in close}
    best = [k for k in known if k in ratio and ratio[k] == max(ratio.values())]  # ties in file order
    return " (did you mean " + " or ".join(f"'{printable(k)}'" for k in best[:3]) + "?)"


def printable(text) -> str:
    from .core.product.problems import printable as esc

    return esc(text)


def check_ids(product, items=(), tools=(), what="item", kinds=None):
    """UsageError for the first unknown id among ``items`` (of ``kinds``: component,
    fastener, subassembly) and ``tools``, naming the nearest known one; an unknown tool
    also lists the tools."""
    kinds = kinds or ("component", "fastener", "subassembly")
    known = [x.id for kind in kinds for x in getattr(product, {"component": "components", "fastener": "fasteners",
                                                                 "subassembly": "subassemblies"}[kind])]
    for x in items:
        if x not in known:
            kind_words = ", ".join(kinds[:-1]) + " or " + kinds[-1] if len(kinds) > 1 else kinds[0]
            hint = did_you_mean(x, known).replace(" (did you mean", "; did you mean").rstrip(")")
            raise UsageError(f"unknown {what} '{printable(x)}': no {kind_words} has that id{hint}")
    tool_ids = [t.id for t in product.tools]
    for t in tools:
        if t not in tool_ids:
            listed = ", ".join(printable(x) for x in tool_ids) or "none"
            raise UsageError(f"unknown tool '{printable(t)}'{did_you_mean(t, tool_ids)}; the tools are: {listed}")


def check_output(dest) -> None:
    """Fail now (before the work) when the output file ``dest`` cannot be written."""
    if not dest or dest == "-":
        return
    from .core.product import files

    try:
        files.check_writable(dest)
    except OSError as exc:
        raise UsageError(str(exc)) from None


def write_file(dest, text: str) -> None:
    """Write text to a file safely (``core.product.files``), or to stdout for '-'."""
    from .core.product import files

    try:
        files.write_text(dest, text)
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise UsageError(str(exc)) from None


# --------------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------------
def load_or_report(path):
    """Load a product, or print its problems (one a line) on stderr and return None."""
    from .core.product.problems import ProductError

    try:
        return load_product(path)
    except ProductError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return None


def write_json(doc, dest) -> None:
    """Write a JSON document to a file path (atomically) or to stdout for '-'."""
    import json

    write_file(dest, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def report(doc, text: str, dest) -> None:
    """A result: its JSON alone on stdout for ``--json -``; else the readable text, and the
    JSON written to the file ``dest`` when one is given: the file first, so that a reader
    of the text that stops early (``| head -1``) cannot lose it."""
    if dest == "-":
        write_json(doc, "-")
        return
    if dest:
        write_json(doc, dest)
    print(text)
    if dest:
        print(f"wrote {printable(dest)}")


def servo_table_for(product, enabled=True, state=None, pairs=None, deadline=None):
    """The servo cost table for ``pairs`` (default: every pair planning can need), or {}
    when the servo is off for this run. A robot or camera that cannot be set up (a tip
    frame the URDF lacks, a home of the wrong length) is a usage error, not a traceback.
    Trajectories stopped by ``deadline`` (time.monotonic()) cost inf and are named on stderr."""
    if not enabled or not product.servo.enabled:
        return {}
    from .core.servo.costs import servo_cost_table
    from .core.servo.tasks import ServoInputError

    short = []
    try:
        table = servo_cost_table(product, pairs=pairs, state=state, deadline=deadline, cut_short=short)
    except ServoInputError as exc:
        raise UsageError(f"{product.source or product.name}: {exc}") from None
    warn_cut_short(short)
    return table


def warn_cut_short(pairs) -> None:
    """Name on stderr the servo trajectories a time limit cut short."""
    if pairs:
        names = ", ".join(f"{item}/{tool}" for item, tool in pairs)
        print(f"disasm: warning: time limit: {len(pairs)} servo trajectories cut short, their tools "
              f"count as unusable (servo cost inf): {names}", file=sys.stderr)


def _deadline(args):
    """time.monotonic() + --time-limit, or None without one; a bad limit is a usage error."""
    if getattr(args, "time_limit", None) is None:
        return None
    if not args.time_limit > 0 or args.time_limit == float("inf"):
        raise UsageError(f"--time-limit must be a positive number of seconds, not {args.time_limit}")
    import time

    return time.monotonic() + args.time_limit


# --------------------------------------------------------------------------------------------
# validate
# --------------------------------------------------------------------------------------------
def cmd_validate(args) -> int:
    from .core.product.problems import ProductError

    status = EXIT_OK
    for path in args.files:
        try:
            product = load_product(path)
        except ProductError as exc:
            status = EXIT_USAGE
            for p in exc.problems:
                print(p)
            continue
        print(
            f"{printable(path)}: valid ({plural(len(product.components), 'component')}, "
            f"{plural(len(product.fasteners), 'fastener')}, "
            f"{plural(len(product.subassemblies), 'subassembly', 'subassemblies')}, "
            f"{plural(len(product.unions), 'union')}, {plural(len(product.tools), 'tool')})"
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
    out = _out_dir(args.out) if args.out else None  # checked before the work
    mx = mxmod.compute_matrices(product, servo_table_for(product, not args.no_servo))
    if args.format == "json":
        doc = mxmod.matrices_to_json(mx)
        if out is not None:
            write_json(doc, str(out / "matrices.json"))
            print(f"wrote {printable(out / 'matrices.json')}")
        else:
            write_json(doc, "-")
        return EXIT_OK
    if args.format == "csv":
        if out is not None:
            for name, _ in mx.named():
                target = out / mxmod.csv_file_name(name)
                write_file(target, mxmod.matrix_csv(mx, name))
                print(f"wrote {printable(target)}")
        else:
            for name, _ in mx.named():
                sys.stdout.write(f"# {name}\n{mxmod.matrix_csv(mx, name)}\n")
        return EXIT_OK
    text = "\n".join(mxmod.matrix_text(mx, name) for name, _ in mx.named())
    if out is not None:
        write_file(out / "matrices.txt", text)
        print(f"wrote {printable(out / 'matrices.txt')}")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _out_dir(path) -> Path:
    """The output folder, made if missing; UsageError when it cannot be made or written."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder '{printable(out)}': {exc.strerror or exc}") from None
    check_output(out / "matrices.txt")
    return out


# --------------------------------------------------------------------------------------------
# plan
# --------------------------------------------------------------------------------------------
def plan_servo_table(product, target, exclude_tools=(), exclude_items=(), enabled=True, deadline=None):
    """The servo costs a plan for ``target`` can use: None when the servo is off (--no-servo
    or servo.enabled false), else {(item, tool): cost} for the pairs planning needs."""
    return plan_tables(product, target, exclude_tools, exclude_items, enabled, deadline)[0]



def plan_tables(product, target, exclude_tools=(), exclude_items=(), enabled=True, deadline=None):
    """(servo table or None, SPEC §7 offenders {(item, tool): {offender: reason}}) for a plan."""
    if not enabled or not product.servo.enabled:
        return None, {}
    from .core.planning.planner import relevant_pairs
    from .core.servo.costs import planning_tables_for
    from .core.servo.tasks import ServoInputError

    def pairs_for(offenders):
        return relevant_pairs(product, target, exclude_tools, exclude_items, offenders)

    short = []
    try:
        tables = planning_tables_for(product, pairs_for, deadline=deadline, cut_short=short)
    except ServoInputError as exc:
        raise UsageError(f"{product.source or product.name}: {exc}") from None
    warn_cut_short(short)
    return tables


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
    check_ids(product, [args.target], what="target", kinds=("component", "subassembly"))
    check_ids(product, args.exclude_item, args.exclude_tool, what="excluded item")
    check_output(args.json)
    deadline = _deadline(args)  # one limit for the servo phase and the search together
    if args.max_states is not None and args.max_states < 1:
        raise UsageError(f"--max-states must be a positive number of states, not {args.max_states}")
    try:
        start = load_state(args.start) if args.start else None
        servo, offenders = plan_tables(product, args.target, args.exclude_tool, args.exclude_item,
                                       enabled=not args.no_servo, deadline=deadline)
        if args.planner == "paper":
            plan = plan_paper(product, args.target, servo, start, args.exclude_tool, args.exclude_item,
                              offenders=offenders)
        else:
            import time

            left = None if deadline is None else max(deadline - time.monotonic(), 0.01)
            plan = plan_optimal(product, args.target, servo, start, args.exclude_tool,
                               args.exclude_item, time_limit=left, max_expansions=args.max_states,
                               offenders=offenders)
    except (PlanningError, PlanStateError) as exc:
        raise UsageError(str(exc)) from None
    except UnreachableTarget as exc:
        print(f"disasm: target {printable(exc.target)} is unreachable:", file=sys.stderr)
        for line in blocking_lines(exc.reasons):
            print(f"  {line}", file=sys.stderr)
        return EXIT_UNREACHABLE
    from .core.planning.explain import notes_text, offender_notes

    notes = notes_text(offender_notes(product, plan, offenders))
    report(plan_to_json(plan), plan_to_text(plan) + ("\n" + notes if notes else ""), args.json)
    if not plan.feasible:
        for reason in plan.reasons:
            print(f"disasm: warning: plan not feasible: {reason}", file=sys.stderr)
    return EXIT_OK


_BLOCKING = (
    # (pattern of a planning rule's reason, the line: what blocks first, then why)
    (r"(?P<name>\S+): fastener (?P<f>\S+) holding it is excluded", "fastener {f} (holds {name}): excluded"),
    (r"(?P<name>\S+): no tool can undo fastener (?P<f>\S+): (?P<why>.*)",
     "fastener {f} (holds {name}): no tool can undo it: {why}"),
    (r"(?P<what>(?:component|subassembly) \S+) cannot come out: (?P<a>\S+) closes (?P<b>\S+)"
     r"(?P<route> \(route [^)]*\))? and (?P=a) is still in (?P<w>.*)",
     "closure {a} closes {b}{route}: {a} is still in {w}, so {what} cannot come out"),
    (r"(?P<name>\S+): no tool can separate (?P<unions>.*) when removing (?P=name): (?P<why>.*)",
     "{unions}: no tool can separate {them} when removing {name}: {why}"),
    (r"(?P<name>\S+) lies in (?P<what>.*), which cannot be taken out", "{what}: holds {name} and cannot be taken out"),
)


def blocking_lines(reasons) -> list:
    """The planning rules' reasons, one line each, what blocks (a union, a fastener) first
    and then why; the rules' indentation (a reason below the one it explains) is kept."""
    import re

    out = []
    for reason in reasons:
        text = printable(reason)
        body = text.lstrip(" ")
        pad = text[: len(text) - len(body)]
        for pattern, line in _BLOCKING:
            m = re.fullmatch(pattern, body)
            if m:
                fields = {k: v or "" for k, v in m.groupdict().items()}
                fields["them"] = "them" if ", union " in fields.get("unions", "") else "it"
                body = line.format(**fields)
                break
        out.append(pad + body)
    return out


# --------------------------------------------------------------------------------------------
# servo, costs
# --------------------------------------------------------------------------------------------
def cmd_servo(args) -> int:
    from .core.servo import costs
    from .core.servo import tasks as servo_tasks

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    check_ids(product, [args.item], [args.tool])
    check_output(args.json)
    deadline = _deadline(args)
    try:
        one = costs.run_one(product, args.item, args.tool, deadline=deadline)
    except servo_tasks.ServoInputError as exc:
        raise UsageError(str(exc)) from None
    report(costs.one_to_json(*one), costs.one_text(*one), args.json)
    return EXIT_OK


def cmd_costs(args) -> int:
    from .core.servo import costs
    from .core.servo.tasks import ServoInputError

    product = load_or_report(args.file)
    if product is None:
        return EXIT_USAGE
    check_output(args.json)
    deadline = _deadline(args)
    try:
        run = costs.run_all(product, deadline=deadline)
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
    check_output(args.json)
    check_output(args.write)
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
        raise UsageError(f"{printable(out)} exists: give another --out, or --force to replace it")
    words = tuple(w.strip() for w in args.fastener_words.split(",") if w.strip()) if args.fastener_words is not None \
        else importing.FASTENER_WORDS
    costs = dict(args.cost) if args.cost else None
    check_output(out)  # before the work
    try:
        product, result = importing.import_assembly(src, out, words, args.up, costs, args.tolerance)
    except importing.AssemblyError as exc:
        raise UsageError(str(exc)) from None
    save_product(product, out, keep_layout=False)  # a new product: --force replaces, not edits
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
                   help="servo costs and then the optimal planner within S seconds in all: servo trajectories "
                        "still running are cut short (named on stderr), the planner returns its best plan "
                        "so far (default 10)")
    p.add_argument("--max-states", type=int, default=None, metavar="N",
                   help="optimal planner: return the best plan so far after expanding N states "
                        "(a limit that gives the same plan on every run and machine)")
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
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="stop the trajectory after S seconds (failure time_limit); default: none")
    p.set_defaults(func=cmd_servo)

    p = sub.add_parser("costs", help="every servo trajectory of the product, batched")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", metavar="OUT", help="write the costs JSON to OUT, or '-' for stdout")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="stop the trajectories still running after S seconds (failure time_limit); default: none")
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
    """Run one command. Every failure is a message on stderr and an exit code: 2 for bad
    input, an unwritable output or a standard output that is closed or full; 130 for
    Ctrl+C, whenever it comes (imports included)."""
    try:
        _restore_sigint()
        if sys.stdout is None:  # started with stdout closed (>&-): nothing could be shown
            print("disasm: standard output is closed", file=sys.stderr)
            return EXIT_USAGE
        args = build_parser().parse_args(argv)
        status = _run(args)
        sys.stdout.flush()  # a full disk shows here, not after the exit status is decided
        return status
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:  # the reader went away (| head): quietly stop, as cat does
        _silence_stdout()
        return EXIT_OK
    except OSError as exc:  # standard output on a full disk, a closed descriptor
        if caused_by_interrupt(exc):
            return _interrupted()
        _silence_stdout()
        print(f"disasm: cannot write to standard output: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:
        if caused_by_interrupt(exc):  # a Ctrl+C that Python wrapped (in a RuntimeError, as a class was made)
            return _interrupted()
        raise


def _interrupted() -> int:
    forget_handled_interrupt()
    print("disasm: interrupted", file=sys.stderr)
    return 130


def program() -> None:
    """The ``disasm`` program: ``main`` with the command line, then exit with its status."""
    try:
        status = main()
    except KeyboardInterrupt:  # in the instant between main's own guard and the next line
        forget_handled_interrupt()
        status = 130
    _ignore_late_sigint()
    sys.exit(status)


def _ignore_late_sigint() -> None:
    """The exit status is decided: a Ctrl+C from now on has nothing left to interrupt. Python
    puts the default handler back while it shuts down (atexit callbacks, module teardown),
    and a Ctrl+C then would kill the process (status -2) or print a traceback; ignored, the
    process ends with the status main returned."""
    import signal

    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        pass


def _restore_sigint() -> None:
    """From here on Ctrl+C is Python's KeyboardInterrupt again (``disasm_gui`` set a
    start-up handler that exits at once, for the imports before this guard)."""
    import signal

    try:
        if signal.getsignal(signal.SIGINT) is not signal.default_int_handler and \
                getattr(signal.getsignal(signal.SIGINT), "__name__", "") == "_interrupted_during_start_up":
            signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:
        pass


# The C extensions a command needs, imported first with Ctrl+C held back: numpy interrupted
# half-way through its import is left broken (a later use crashes the process), so these
# imports finish and the interrupt is acted on right after. numba (LLVM, the servo kernel)
# is one of them: a Ctrl+C during its import ended the process with status -2; so is trimesh
# (the mesh checks of loading), which keeps an interrupted optional import as a broken stub.
NATIVE_IMPORTS = {
    "matrices": ("numpy",),
    "plan": ("numpy", "pinocchio", "coal", "trimesh", "numba"),
    "servo": ("numpy", "pinocchio", "coal", "trimesh", "numba"),
    "costs": ("numpy", "pinocchio", "coal", "trimesh", "numba"),
    "infer": ("numpy", "coal", "trimesh"),
    "import": ("numpy", "coal", "trimesh"),
}


def _import_native(names) -> None:
    import importlib

    with interrupts_held():
        for name in names:
            try:
                importlib.import_module(name)
            except ImportError:
                pass  # the command's own import says what is missing


def _run(args) -> int:
    from .core.product.problems import ProductError

    _import_native(NATIVE_IMPORTS.get(args.command, ()))
    try:
        return args.func(args)
    except UsageError as exc:
        print(f"disasm: {printable(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except ProductError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return EXIT_USAGE


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's last flush cannot fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, AttributeError, ValueError):
        pass


if __name__ == "__main__":
    program()
