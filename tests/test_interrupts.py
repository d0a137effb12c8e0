"""core/interrupts.py: Ctrl+C held back for a block, and errors a KeyboardInterrupt became."""

import os
import signal
import threading

import pytest

from disasm_gui.core import interrupts


def _sigint_now():
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(1000):  # Python acts on a signal between bytecodes: give it some
        pass


def test_a_sigint_in_the_block_is_raised_when_it_ends():
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.held():
            _sigint_now()
            steps.append("after the signal")
            _sigint_now()  # a second one is the same interrupt
            steps.append("end of the block")
    assert steps == ["after the signal", "end of the block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_a_sigint_nothing_is_raised_and_the_handler_is_put_back():
    with interrupts.held():
        value = 1 + 1
    assert value == 2
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_error_in_the_block_goes_through_and_the_handler_is_put_back():
    with pytest.raises(ValueError):
        with interrupts.held():
            raise ValueError("inside")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_nested_blocks_raise_once_at_the_outer_end():
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.held():
            with interrupts.held():
                _sigint_now()
                steps.append("inner end")
            steps.append("outer end")
    assert steps == ["inner end", "outer end"]


def test_another_handler_is_left_alone():
    seen = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
    try:
        with interrupts.held():
            assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
            _sigint_now()
        assert seen == [signal.SIGINT]
    finally:
        signal.signal(signal.SIGINT, previous)


def test_outside_the_main_thread_it_changes_nothing():
    result = []

    def work():
        with interrupts.held():
            result.append(signal.getsignal(signal.SIGINT) is signal.default_int_handler)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert result == [True]


class _Interrupting:
    def __set_name__(self, owner, name):
        raise KeyboardInterrupt


def test_an_interrupt_python_wrapped_as_a_class_was_made_is_told():
    with pytest.raises(BaseException) as info:
        type("Shape", (), {"placement": _Interrupting()})
    assert interrupts.caused_by_interrupt(info.value)


def test_errors_that_are_not_interrupts():
    assert not interrupts.caused_by_interrupt(ValueError("x"))
    try:
        try:
            raise OSError("first")
        except OSError as first:
            raise RuntimeError("second") from first
    except RuntimeError as exc:
        assert not interrupts.caused_by_interrupt(exc)
    a, b = ValueError("a"), ValueError("b")
    a.__context__, b.__context__ = b, a  # a cycle ends the walk
    assert not interrupts.caused_by_interrupt(a)


def test_an_error_raised_while_an_interrupt_was_handled_is_told():
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("cleaning up")
    except OSError as exc:
        assert interrupts.caused_by_interrupt(exc)
