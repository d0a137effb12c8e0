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
from .core.problems import ProductError
from .core.productfile import load_product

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
    from .core.productfile import atomic_write_text

    try:
        atomic_write_text(dest, text)
    except OSError as exc:
        raise UsageError(f"cannot write '{dest}': {exc.strerror or exc}") from None


def servo_table_for(product, enabled=True, state=None):
    """The servo cost table planning uses, or {} when the servo is off for this run."""
    if not enabled or not product.servo.enabled:
        return {}
    from .core.costs import servo_cost_table

    return servo_cost_table(product, state=state)


# --------------------------------------------------------------------------------------------
# validate
# --------------------------------------------------------------------------------------------
def cmd_validate(args) -> int:
    from .core.productfile import check_file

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
    from .core import matrices as mxmod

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
            from .core.productfile import atomic_write_text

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
        from .core.productfile import atomic_write_text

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
