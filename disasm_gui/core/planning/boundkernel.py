"""Compiled (numba) tool-change bounds of the optimal planner's heuristic.

``planner.Search.change_bound`` and ``planner.Search.tool_bounds`` run a DP over the chain
graph of a state's extraction set (``Search._chain_graph``) for every state the search
meets; at 300 components that DP is most of the search's time. The functions here are the
same DPs over the graph packed into arrays (``pack``, once per extraction set), with the
same arithmetic in the same order, so they give the same floats (the tests compare them
on random states):

- ``change_bound``: per node, the dearest chain's bound for each set S of tools the last
  operation may have used (an array over the 2^n_tools sets, -1 where no chain ends so);
- ``tool_bounds``: per tool, the two-class DP (t may be on / t is off), for the mounts
  and for the mounts-or-extra-operation-cost variant.

Numba is imported and the functions compiled (or read from numba's on-disk cache) by
``load()``. A search that has run a while starts it in a thread when numba's cache holds
them (``load_in_background``: about half a second, mostly numba's import) and switches
once they are ready; a first compile (several seconds) is left to ``load()``'s own callers
(the tests) and to the separate process the app starts on a fresh install
(``warmup.warm_cache_elsewhere``). Without numba or its cache, when it fails, or with more
tools than ``MAX_TOOLS``, the planner's Python DPs run.
"""

from __future__ import annotations

import importlib.util
import threading
import time

import numpy as np

from .. import interrupts, numbacache

MAX_TOOLS = 8  # the change DP keeps 2^n_tools values per node
_compiled = {}  # name -> numba dispatcher, filled by load()
_failed = []  # why numba could not be used in this process
_started = []  # the thread of load_in_background(), while it looks at the cache (and after it loaded)
_lock = threading.Lock()  # one load() at a time
LOOK_AGAIN = 5.0  # s: load_in_background looks at the cache again after finding it without the DPs
_next_look = [0.0]  # time.monotonic() before which it does not look again


def available() -> bool:
    """numba is installed (nothing imported) and has not failed in this process."""
    return not _failed and importlib.util.find_spec("numba") is not None


def loaded() -> bool:
    return "tools" in _compiled


def load() -> bool:
    """Import numba and compile the DPs (from numba's cache after the first time); False
    without numba, where it has no cache, or when it failed before in this process. The
    DPs are published (``loaded()``) only once compiled, so another thread that sees them
    never waits for a compile."""
    if not available():
        return False
    if loaded():
        return True
    with _lock:
        if loaded():
            return True
        try:
            with interrupts.held():  # Ctrl+C waits for numba, in the main thread (core/interrupts.py)
                import numba

                def jit(f):
                    # numba's on-disk cache (core/numbacache.py finds it); where it has no place
                    # (RuntimeError) the Python DPs run
                    return numba.njit(cache=True, nogil=True)(f)

                ready = {"changes": jit(_change_bound), "tools": jit(_tool_bounds)}
                _warm_up(ready)
        except Exception as exc:  # numba missing or unusable: the Python DPs run
            _failed.append(f"{type(exc).__name__}: {exc}")
            return False
        _compiled.update(ready)
    return True


def load_in_background() -> None:
    """Start a daemon thread that calls ``load()`` when numba's cache holds the DPs
    (``cached``, which reads the cache's index and so imports numba): that takes about half
    a second, in which a search goes on with the Python DPs; it switches when ``loaded()``.
    One such thread at a time, and without the cache another only ``LOOK_AGAIN`` seconds
    later (the warming process may still be filling it). A first compile takes several
    seconds of the processor a search is using (and a process that ends first keeps
    nothing), so a search never starts one: ``load()`` does, which the tests call, and so
    does ``warmup.warm_cache_elsewhere``'s process."""
    if loaded() or _failed or _started or time.monotonic() < _next_look[0]:
        return
    _started.append(threading.Thread(target=_load_if_cached, name="boundkernel-load", daemon=True))
    _started[0].start()


def _load_if_cached() -> None:
    if cached():
        load()
    else:
        _next_look[0] = time.monotonic() + LOOK_AGAIN
        _started.clear()


def cached() -> bool:
    """Whether numba's cache holds both DPs (core/numbacache.py). numba checks the source's stamp
    itself when it loads them; should it find them stale (this file edited since) it
    compiles, in ``load_in_background``'s thread. (Comparing the files' times instead refused
    a cache numba itself loads, and the search ran on the Python DPs: 8× fewer states.)"""
    return available() and numbacache.cache_holds([_change_bound, _tool_bounds])


def pack(graph, deltas, n_tools: int, change) -> tuple:
    """The chain graph (``Search._chain_graph``: nodes, preds, options) and its node
    deltas (``Search._node_deltas``) as arrays for the compiled DPs."""
    nodes, preds, options = graph
    n = len(nodes)
    is_choice = np.zeros(n, np.bool_)
    some = np.zeros(n, np.int64)
    need = np.zeros(n, np.int64)
    required = np.zeros(n, np.bool_)
    cheapest = np.zeros(n)
    fastener = np.full(n, -1, np.int64)
    has_hits = np.zeros(n, np.bool_)
    hit_ptr = np.zeros(n + 1, np.int64)
    hit_mask, hit_cost = [], []
    pred_ptr = np.zeros(n + 1, np.int64)
    pred_idx = []
    opt_ptr = np.zeros(n + 1, np.int64)
    row_ptr = [0]
    row_idx = []
    for i, (kind, index, s, hits, req, cheap) in enumerate(nodes):
        is_choice[i] = kind == "c"
        some[i] = s
        required[i] = req
        cheapest[i] = cheap
        if kind == "f":
            fastener[i] = index
        need[i] = need_mask(s, hits)
        if hits is not None:
            has_hits[i] = True
            for H, cost in hits:
                hit_mask.append(H)
                hit_cost.append(cost)
        hit_ptr[i + 1] = len(hit_mask)
        pred_idx.extend(preds[i])
        pred_ptr[i + 1] = len(pred_idx)
        for row in options.get(i, ()):
            row_idx.extend(row)
            row_ptr.append(len(row_idx))
        opt_ptr[i + 1] = len(row_ptr) - 1
    delta = np.array(deltas, dtype=float).reshape(n, n_tools) if n else np.zeros((0, n_tools))
    return (is_choice, some, need, required, cheapest, fastener, has_hits, hit_ptr,
            np.array(hit_mask, np.int64), np.array(hit_cost, float), pred_ptr, np.array(pred_idx, np.int64),
            opt_ptr, np.array(row_ptr, np.int64), np.array(row_idx, np.int64), delta,
            np.array(change, float),
            # for removed_nodes: the fastener nodes' positions, their fasteners, and the
            # number of fastener bits to read
            np.flatnonzero(fastener >= 0), fastener[fastener >= 0], int(fastener.max(initial=-1)) + 1)


def need_mask(some: int, hits) -> int:
    """The tools a chain-graph node must mount: its only tool (``hits`` None), or those in
    each of its least tool sets."""
    if hits is None:
        return some if some and some & (some - 1) == 0 else 0
    both = -1
    for H, _cost in hits:
        both &= H
    return both


def bit_array(mask: int, n: int) -> np.ndarray:
    """Bits 0..n-1 of a non-negative mask as a boolean array (bit i at index i)."""
    raw = np.frombuffer(mask.to_bytes(max(n + 7, mask.bit_length() + 7, 8) // 8, "little"), np.uint8)
    return np.unpackbits(raw, bitorder="little")[:n].view(np.bool_)


def removed_nodes(packed, Fr: int) -> np.ndarray:
    """Which fastener nodes of a packed graph are removed in Fr (the DPs skip them)."""
    positions, fasteners, n_bits = packed[17], packed[18], packed[19]
    removed = np.zeros(len(packed[5]), np.bool_)
    if n_bits:
        removed[positions] = bit_array(Fr, n_bits)[fasteners]
    return removed


def change_bound(packed, removed, m: int, compiled=_compiled) -> float:
    return compiled["changes"](*packed[:15], packed[16], removed, m)


def tool_bounds(packed, removed, m: int, compiled=_compiled) -> tuple:
    mounts, extra = compiled["tools"](packed[0], packed[1], packed[2], packed[3], packed[10], packed[11],
                                      packed[12], packed[13], packed[14], packed[15], packed[16], removed, m)
    return mounts.tolist(), extra.tolist()


def _warm_up(compiled) -> None:
    """One call of each function on a one-node graph, with the types of every later call."""
    graph = ((("f", 0, 1, None, True, 1.0),), ((),), {})
    packed = pack(graph, ((0.0,),), 1, [1.0])
    removed = removed_nodes(packed, 0)
    change_bound(packed, removed, -1, compiled)
    tool_bounds(packed, removed, -1, compiled)


def _change_bound(is_choice, some, need, required, cheapest, fastener, has_hits, hit_ptr, hit_mask,
                  hit_cost, pred_ptr, pred_idx, opt_ptr, row_ptr, row_idx, change, removed, m):
    """``Search.change_bound`` over a packed graph: best[i, S] = the dearest chain's bound
    ending at node i with the last tool in S (-1: none)."""
    n = is_choice.shape[0]
    n_sets = 1
    for _t in range(change.shape[0]):
        n_sets *= 2
    start = 0 if m < 0 else 1 << m
    best = np.full((n, n_sets), -1.0)
    top = 0.0
    for i in range(n):
        if is_choice[i]:
            n_rows = opt_ptr[i + 1] - opt_ptr[i]
            if n_rows == 0:
                continue
            merged = np.full((n_rows, n_sets), -1.0)
            ceiling = np.inf
            empty = False
            for r in range(n_rows):
                row = opt_ptr[i] + r
                for k in range(row_ptr[row], row_ptr[row + 1]):
                    v = row_idx[k]
                    for S in range(n_sets):
                        if best[v, S] > merged[r, S]:
                            merged[r, S] = best[v, S]
                dearest = -1.0
                for S in range(n_sets):
                    if merged[r, S] >= 0.0 and merged[r, S] > dearest:
                        dearest = merged[r, S]
                if dearest < 0.0:
                    empty = True
                ceiling = min(ceiling, dearest)
            if empty:
                continue
            values = np.unique(merged.ravel())
            for v in values:
                if v < 0.0 or v > ceiling:
                    continue
                S = 0
                for r in range(n_rows):
                    for S2 in range(n_sets):
                        if merged[r, S2] >= 0.0 and merged[r, S2] >= v:
                            S |= S2
                if v > best[i, S]:
                    best[i, S] = v
                if v > top:
                    top = v
            continue
        best[i, start] = 0.0
        for k in range(pred_ptr[i], pred_ptr[i + 1]):
            p = pred_idx[k]
            for S in range(n_sets):
                if best[p, S] > best[i, S]:
                    best[i, S] = best[p, S]
        s = some[i]
        if s == 0 or removed[i]:
            continue
        dearest = -1.0
        for S in range(n_sets):
            v = best[i, S]
            if v < 0.0:
                continue
            if not has_hits[i]:
                c = 0.0 if S & s else cheapest[i]
            else:
                c = np.inf
                for h in range(hit_ptr[i], hit_ptr[i + 1]):
                    on = 0.0
                    both = hit_mask[h] & S
                    for t in range(change.shape[0]):
                        if both >> t & 1 and change[t] > on:
                            on = change[t]
                    if hit_cost[h] - on < c:
                        c = hit_cost[h] - on
            if v + c > dearest:
                dearest = v + c
        if dearest > best[i, s]:
            best[i, s] = dearest
            if required[i] and dearest > top:
                top = dearest
    return top


def _tool_bounds(is_choice, some, need, required, pred_ptr, pred_idx, opt_ptr, row_ptr, row_idx, delta,
                 change, removed, m):
    """``Search.tool_bounds`` over a packed graph: (mounts, extra) per tool."""
    n = is_choice.shape[0]
    n_tools = change.shape[0]
    mounts = np.zeros(n_tools)
    extra = np.zeros(n_tools)
    on_v = np.empty(n)
    off_v = np.empty(n)
    for t in range(n_tools):
        cost = change[t]
        if cost <= 0.0:
            continue
        bit = 1 << t
        for with_ops in range(2):
            on0, off0 = (0.0, -1.0) if m == t else (-1.0, 0.0)
            top = 0.0
            for i in range(n):
                if is_choice[i]:
                    on, off, ceiling = -1.0, -1.0, np.inf
                    n_rows = opt_ptr[i + 1] - opt_ptr[i]
                    for r in range(n_rows):
                        row = opt_ptr[i] + r
                        r_on, r_off = -1.0, -1.0
                        for k in range(row_ptr[row], row_ptr[row + 1]):
                            v = row_idx[k]
                            r_on = max(r_on, on_v[v])
                            r_off = max(r_off, off_v[v])
                        ceiling = min(ceiling, max(r_on, r_off))
                        on = max(on, r_on)
                    if n_rows == 0 or ceiling < 0.0:
                        on, off = -1.0, -1.0
                    else:
                        off = ceiling if ceiling > on else -1.0
                        on = min(ceiling, on) if on >= 0.0 else -1.0
                        top = max(top, ceiling)
                    on_v[i] = on
                    off_v[i] = off
                    continue
                on, off = on0, off0
                for k in range(pred_ptr[i], pred_ptr[i + 1]):
                    p = pred_idx[k]
                    if on_v[p] > on:
                        on = on_v[p]
                    if off_v[p] > off:
                        off = off_v[p]
                if some[i] == 0 or removed[i]:
                    on_v[i] = on
                    off_v[i] = off
                    continue
                if some[i] & bit:
                    pay = cost if need[i] & bit else 0.0
                    if with_ops:
                        pay = min(cost, max(pay, delta[i, t]))
                    v = max(on, off + pay if off >= 0.0 else off)
                    if v > on:
                        on = v
                else:
                    v = max(on, off)
                    if v > off:
                        off = v
                if required[i] and v > top:
                    top = v
                on_v[i] = on
                off_v[i] = off
            if with_ops:
                extra[t] = top
            else:
                mounts[t] = top
    return mounts, extra
