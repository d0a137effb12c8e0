"""Ctrl+C ends ``disasm`` and ``disasm-gui`` with "interrupted" and status 130, also when the
KeyboardInterrupt comes out of code Python runs from a string (``exec``/``eval`` of text, as
``dataclass`` and ``namedtuple`` do while modules import) and the program was started with
``python -m``: CPython then notes the interrupt as unhandled and, unless told otherwise, kills
the process with SIGINT (status -2) after the program chose 130. CI saw it once in the hostile
corpus (SIGINT 0.8 s after numpy starts loading); here the interrupt is put inside such code."""

import subprocess
import sys
import textwrap

import pytest

# The command's work, replaced by code run from a string that interrupts itself.
INTERRUPTED_IN_TEXT = """
import os, signal

def interrupted_in_text(*args, **kwargs):
    exec("os.kill(os.getpid(), signal.SIGINT)\\nfor _ in range(10 ** 8): pass",
         {"os": os, "signal": signal})
    return 0
"""

PROGRAMS = {
    "disasm": INTERRUPTED_IN_TEXT + textwrap.dedent("""
        import sys
        import disasm_gui.cli as cli
        cli._run = interrupted_in_text
        sys.argv = ["disasm", "validate", "no-such-file.yaml"]
        cli.program()
    """),
    "disasm-gui": INTERRUPTED_IN_TEXT + textwrap.dedent("""
        import sys
        import disasm_gui.app.main as app
        app._main = interrupted_in_text
        sys.exit(app.main([]))
    """),
}


def run_as_module(folder, name: str, code: str, timeout=60):
    """``code`` run as ``python -m <name>`` (the form CPython ends with SIGINT), from ``folder``."""
    (folder / f"{name}.py").write_text(code)
    return subprocess.run([sys.executable, "-m", name], cwd=folder, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_interrupt_inside_text_code_run_as_module_exits_130(tmp_path, name):
    out = run_as_module(tmp_path, "interrupted_program", PROGRAMS[name])
    assert out.returncode == 130, (out.returncode, out.stderr)
    assert out.stderr == f"{name}: interrupted\n"


def test_python_itself_kills_the_process_without_being_told(tmp_path):
    """The behaviour the programs guard against is real on this Python: the same module,
    without the programs' handling, ends with -2 although it asked for 130."""
    code = INTERRUPTED_IN_TEXT + textwrap.dedent("""
        import sys
        try:
            interrupted_in_text()
        except KeyboardInterrupt:
            pass
        sys.exit(130)
    """)
    out = run_as_module(tmp_path, "bare_program", code)
    assert out.returncode == -2, (out.returncode, out.stderr)


def test_interrupt_wrapped_by_python_as_a_class_is_made_exits_130(tmp_path):
    """A Ctrl+C inside a ``__set_name__`` (as a dataclass field is made while a module imports)
    reaches the program as a RuntimeError on Python 3.11 (its cause the KeyboardInterrupt):
    still "interrupted" and 130, no traceback."""
    program = textwrap.dedent("""
        import sys
        import disasm_gui.cli as cli

        class Field:
            def __set_name__(self, owner, name):
                raise KeyboardInterrupt

        def made_while_interrupted(*args, **kwargs):
            class Shape:
                placement = Field()
            return 0

        cli._run = made_while_interrupted
        sys.argv = ["disasm", "validate", "no-such-file.yaml"]
        cli.program()
    """)
    out = run_as_module(tmp_path, "wrapped_program", program)
    assert (out.returncode, out.stderr) == (130, "disasm: interrupted\n")


def test_a_command_error_that_is_not_an_interrupt_is_not_called_one(tmp_path):
    program = textwrap.dedent("""
        import sys
        import disasm_gui.cli as cli

        def broken(*args, **kwargs):
            raise RuntimeError("a bug")

        cli._run = broken
        sys.argv = ["disasm", "validate", "no-such-file.yaml"]
        cli.program()
    """)
    out = run_as_module(tmp_path, "broken_program", program)
    assert out.returncode == 1
    assert out.stderr.rstrip().endswith("RuntimeError: a bug")


def test_numba_loading_the_servo_kernel_finishes_before_ctrl_c_acts(tmp_path):
    """A SIGINT while ``kernel.load()`` has numba make its dispatchers waits: all six are made
    (the kernel is loaded, not half of it) and the KeyboardInterrupt comes after."""
    pytest.importorskip("numba")
    program = textwrap.dedent("""
        import os, signal
        import numba
        from disasm_gui.core.servo import kernel

        real, made = numba.njit, []

        def njit(*args, **kwargs):
            if not made:
                os.kill(os.getpid(), signal.SIGINT)
            made.append(1)
            return real(*args, **kwargs)

        numba.njit = njit
        try:
            kernel.load()
            print("not interrupted")
        except KeyboardInterrupt:
            print("interrupted after", len(made), kernel.loaded())
    """)
    out = run_as_module(tmp_path, "loading_program", program, timeout=120)
    assert out.stdout == "interrupted after 6 True\n", out.stdout + out.stderr
