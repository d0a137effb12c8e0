"""Where numba's on-disk cache of a compiled function is, and whether it holds the function
fresh (the kernels: servo/kernel.py, servo/checkkernel.py, planning/boundkernel.py).

A first compile takes seconds: about 9 s for the servo loop and 8 s for the SPEC §7
checks on a slow machine, together more than a ``disasm plan``'s default 10 s limit, which
then cut every trajectory short. The numpy loops run the same steps in less time than that
on products of a few hundred parts (desktop_pc's 184 trajectories and their checks: 0.5 s).
So a run uses a kernel only when it is loaded already or numba's cache holds it (reading it
takes ~0.3 s, mostly importing numba): ``ready()`` in each kernel module. Compiling is left to
``load()``'s explicit callers (the tests, the benchmarks) and to the low-priority process the
app starts as it opens (core/warmup.py), after which later runs find the cache.

``cache_holds`` looks where numba itself looks (the first of ``numba.core.caching``'s
locators that applies, numba 0.60-0.68): ``$NUMBA_CACHE_DIR/<folder>_<sha1 of the folder>``
when it is set, else the ``__pycache__`` beside the source when it can be written, else the
user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``, then ``numba/``, then the same
sub-folder). The source is the function's ``co_filename``: in a frozen app, the path it was
built from (numba caches a frozen app's functions in the user's folder when that is gone).
An index counts only when numba would use it (``fresh``: its numba version and source
stamp); a stale one (the kernel edited, or upgraded) would have numba compile again.
Imports nothing of the core.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import os
import pickle
import sys
from pathlib import Path


def cache_holds(functions) -> bool:
    """Whether numba's cache has an index file for every one of ``functions`` (Python
    functions, or numba dispatchers: their ``py_func``); False without numba (``fresh``
    reads numba's installed version)."""
    for f in functions:
        f = getattr(f, "py_func", f)
        index = index_path(f)
        if index is None or not index.is_file() or not fresh(index, f.__code__.co_filename):
            return False
    return True


def fresh(index: Path, source: str) -> bool:
    """Whether numba would use this index file: written by the numba installed here, for
    the source as it is now. numba's stamp is the sha256 of the source (numba 0.68; its
    (mtime, size) before), of the executable in a frozen app, so an index the tests wrote
    next to the sources is stale to the bundle built from them. Reading the stamp unpickles
    the index (which imports numba: a fresh one is loaded right after anyway)."""
    try:
        with open(index, "rb") as fh:
            version = pickle.load(fh)
            if version != importlib.metadata.version("numba"):
                return False
            stamp, _ = pickle.loads(fh.read())
        path = sys.executable if getattr(sys, "frozen", False) else source
        if isinstance(stamp, bytes):
            return stamp == hashlib.sha256(Path(path).read_bytes()).digest()
        st = os.stat(path)
        return tuple(stamp) == (st.st_mtime, st.st_size)
    except Exception:  # unreadable, another format, no metadata: numba may not use it
        return False


def index_path(f):
    """The index file numba's cache keeps ``f``'s compiled versions under, or None."""
    f = getattr(f, "py_func", f)
    code = f.__code__
    folder = cache_folder(code.co_filename)
    if folder is None:
        return None
    qualname = f.__qualname__.replace("<", "").replace(">", "")
    tag = f"py{sys.version_info.major}{sys.version_info.minor}{getattr(sys, 'abiflags', '')}"
    return folder / f"{Path(code.co_filename).stem}.{qualname}-{code.co_firstlineno}.{tag}.nbi"


def cache_folder(source: str):
    """The folder numba keeps the cache of functions defined in ``source`` in, or None where
    it has none: the first of its locators that applies."""
    folder = os.path.dirname(os.path.abspath(source))
    sub = f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / sub
    exists = os.path.exists(source)
    in_tree = Path(folder) / "__pycache__"
    if exists and os.access(in_tree if in_tree.is_dir() else folder, os.W_OK):
        return in_tree
    if exists or getattr(sys, "frozen", False):
        return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba" / sub
    return None
