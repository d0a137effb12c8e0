"""The compiled tool-change bounds (boundkernel) equal the planner's Python DPs."""

import random
import threading

import pytest

from disasm_gui.core.planning import boundkernel
from disasm_gui.core.planning.planner import Search, plan_optimal
from disasm_gui.core.planning.rules import Rules
from disasm_gui.core.product.generate import generate_modular_product, random_servo_table

from test_planner import random_start, targets

pytestmark = pytest.mark.skipif(not boundkernel.load(), reason=f"numba unusable here: {boundkernel._failed}")


def bounds(search, E, Fr, m, compiled):
    search.compiled = compiled
    return search.change_bound(E, Fr, m), search.tool_bounds(E, Fr, m), search.heuristic(E, Fr, m)


@pytest.mark.parametrize("seed", range(9000, 9040))
def test_compiled_bounds_equal_the_python_ones_on_random_states(seed):
    """Same floats, bit for bit, from random states of modular products (route choices,
    union and group nodes, conditional fasteners) with 2 to 5 tools."""
    rng = random.Random(seed)
    product = generate_modular_product(rng.choice([8, 12, 20, 40, 80]), seed, n_tools=rng.randint(2, 5))
    servo = random_servo_table(product, seed, inf_share=0.0)
    rules = Rules(product, servo)
    checked = 0
    for target in rng.sample(targets(product), min(2, len(targets(product)))):
        python = Search(rules, rules.target_index(target), rules.state_bits(None), 10.0)
        compiled = Search(rules, rules.target_index(target), rules.state_bits(None), 10.0)
        for _ in range(12):
            start = random_start(product, rng, rng.randint(0, 8))
            if target in start.extracted:
                continue
            E, Fr, m = rules.state_bits(start)
            if compiled._chain_graph(E) is None:
                continue
            want = bounds(python, E, Fr, m, False)
            got = bounds(compiled, E, Fr, m, True)
            assert got == want
            checked += 1
    assert checked > 0


def test_a_search_switches_to_the_compiled_bounds_with_the_same_result(monkeypatch):
    """A search uses the compiled bounds once they are loaded; its plan and its count of
    states are those of a search with the Python bounds only."""
    from disasm_gui.core.planning import planner

    product = generate_modular_product(160, 2, free_tool_changes=False)
    servo = random_servo_table(product, 2, inf_share=0.0)
    runs = []
    original = planner.Search._maybe_compile
    for hidden in (True, False):
        with monkeypatch.context() as patch:
            if hidden:  # as in a process without numba's cache: never loaded
                patch.setattr(boundkernel, "loaded", lambda: False)
                patch.setattr(boundkernel, "load_in_background", lambda: None)
            switched = []

            def spy(self):
                original(self)
                if self.compiled and not switched:
                    switched.append(self.expanded)

            patch.setattr(planner.Search, "_maybe_compile", spy)
            plan = plan_optimal(product, "part82", servo, max_expansions=3000)
            runs.append((plan.total_cost, plan.states_expanded, repr(plan.steps), bool(switched)))
    assert runs[0][:3] == runs[1][:3]
    assert not runs[0][3] and runs[1][3]


def test_bit_array_reads_each_bit_of_a_mask():
    rng = random.Random(3)
    for _ in range(200):
        n = rng.randint(1, 700)
        mask = rng.getrandbits(rng.randint(0, 800))
        got = boundkernel.bit_array(mask, n)
        assert got.dtype == bool and len(got) == n
        assert got.tolist() == [bool(mask >> i & 1) for i in range(n)]
    assert boundkernel.bit_array(0, 1).tolist() == [False]


def test_the_background_load_looks_at_the_cache_again_later(monkeypatch):
    """Without the cache the thread ends without loading, and a search asks again only
    LOOK_AGAIN seconds later (the warming process may still be at it); once the cache holds
    the DPs the next look loads them."""
    monkeypatch.setattr(boundkernel, "_compiled", {})
    monkeypatch.setattr(boundkernel, "_started", [])
    monkeypatch.setattr(boundkernel, "_next_look", [0.0])
    holds, looks, loads = [False], [], []
    monkeypatch.setattr(boundkernel, "cached", lambda: looks.append(1) or holds[0])
    monkeypatch.setattr(boundkernel, "load", lambda: loads.append(1))

    def look():
        """How many times the cache was looked at by the thread this call started."""
        before = len(looks)
        boundkernel.load_in_background()
        for thread in threading.enumerate():
            if thread.name == "boundkernel-load":
                thread.join(timeout=10)
        return len(looks) - before

    assert look() == 1 and loads == [] and boundkernel._started == []
    assert look() == 0  # too soon
    holds[0] = True
    assert look() == 0  # still too soon
    boundkernel._next_look[0] = 0.0  # LOOK_AGAIN seconds later
    assert look() == 1 and loads == [1]
