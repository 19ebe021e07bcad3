"""How the kernel is compiled: numba's decorators, the list of compiled functions, and the guard
that keeps numba's on-disk cache from serving stale code.

The kernel functions are cached on disk (``cache=True``), so numba's compile cost (a minute or
more) is paid once per machine. numba checks a cached function only against its own source
file, yet the cached code also holds what it took from elsewhere at compile time: the functions
it calls in the other kernel modules, and constants such as the friction laws' slots, which
are derived from the laws' declaration in :mod:`stickslip.model`. After an edit there (a field
added to a law) the cache would run the old slots. So the kernel's :func:`fingerprint` covers
the source of every kernel module and every constant they hold, and :func:`refresh_stale_cache`
flushes the cache of every kernel function when the fingerprint it was compiled under (kept
beside the cache) differs.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

import numba
import numpy as np

#: Every compiled kernel function, in the order of definition.
KERNEL_FUNCTIONS: list = []
#: Where the fingerprint of the cached kernel is kept, beside numba's cache files.
FINGERPRINT_FILE = "stickslip-kernel.fingerprint"


def kernel(fn):
    """A compiled kernel function (cached on disk, releasing the GIL)."""
    dispatcher = numba.njit(cache=True, nogil=True)(fn)
    KERNEL_FUNCTIONS.append(dispatcher)
    return dispatcher


def kernel_inline(fn):
    """A small kernel helper inlined into its callers at numba-IR level: a plain call would pass
    every array argument with reference-count updates, which costs more than its arithmetic."""
    dispatcher = numba.njit(cache=True, nogil=True, inline="always")(fn)
    KERNEL_FUNCTIONS.append(dispatcher)
    return dispatcher


def fingerprint(modules: Iterable[ModuleType]) -> str:
    """Hash of the kernel: the source of each module and its module-level numbers and arrays
    (what numba freezes into compiled code, including what a module imported)."""
    digest = hashlib.sha256()
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
        for name, value in sorted(vars(module).items()):
            if isinstance(value, (bool, int, float)):
                digest.update(f"{name}={value!r};".encode())
            elif isinstance(value, np.ndarray):
                digest.update(name.encode() + value.tobytes())
    return digest.hexdigest()


def refresh_stale_cache(functions: Iterable, current: str) -> bool:
    """Flush the on-disk cache of ``functions`` unless it was compiled under ``current``.

    Call it before any of them runs. Returns whether the cache was flushed (it then recompiles
    on first use, and ``current`` is recorded).
    """
    functions = list(functions)
    paths = {getattr(getattr(f, "stats", None), "cache_path", None) for f in functions}
    files = [Path(p) / FINGERPRINT_FILE for p in paths if p is not None]
    if not files:  # caching disabled (e.g. NUMBA_DISABLE_JIT)
        return False
    if all(f.is_file() and f.read_text() == current for f in files):
        return False
    for f in functions:
        f.recompile()  # with no compiled signature yet: empties its cache index
    for f in files:
        try:
            tmp = f.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(current)
            os.replace(tmp, f)
        except OSError:  # a read-only cache: numba cannot write there either
            pass
    return True
