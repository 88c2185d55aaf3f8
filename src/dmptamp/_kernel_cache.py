"""numba's on-disk cache of dmptamp's compiled functions, kept consistent across modules.

numba caches each ``cache=True`` function beside its source (``__pycache__/*.nbi``, the index,
and ``*.nbc``, the code) and drops an entry when the function's *own* file changes, but not when
a compiled function it calls from another file changes: numba's "Notes on Caching" list this
among the cache's limitations (changes in symbols defined in a different file are not
recognised). A compiled movement (:mod:`dmptamp.sim.movement`) would keep calling the old check
kernels after :mod:`dmptamp.sim._check_context` changed, in a checkout updated in place (an
installed package is rewritten whole, so its files' stamps all change).

So one stamp covers every module with compiled functions (:data:`COMPILED_MODULES`: their sizes
and modification times): when it differs from the one recorded, every cached entry of the
package is dropped before numba loads one, and the kernels compile afresh (one to two minutes;
``dmptamp warmup``). ``import dmptamp`` checks it (a few file stats; nothing is imported).
With ``NUMBA_CACHE_DIR`` set numba caches there instead, which this does not reach.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

#: Every module of the package with numba-compiled functions, relative to the package.
COMPILED_MODULES = (
    "shapes/compiled_cost.py",
    "sim/_check_context.py",
    "sim/_check_kernels.py",
    "sim/_check_paths.py",
    "sim/_native.py",
    "sim/kinematics.py",
    "sim/movement.py",
    "sim/observe.py",
    "sim/sweep.py",
    "sim/topdown.py",
    "symbolic/strips.py",
    "tamp/encode.py",
    "timing/path.py",
    "timing/spline.py",
    "timing/topp.py",
)
#: Where the stamp of the cached entries is kept, relative to the package.
STAMP = Path("__pycache__") / "compiled-sources.stamp"


def sources_stamp(root: Path, modules: Sequence[str] = COMPILED_MODULES) -> str:
    """The stamp of the compiled modules under ``root``: a hash of each one's path, size and
    modification time (a missing module counts as such)."""
    digest = hashlib.sha256()
    for rel in modules:
        try:
            st = os.stat(root / rel)
            digest.update(f"{rel} {st.st_size} {st.st_mtime_ns}\n".encode())
        except OSError:
            digest.update(f"{rel} missing\n".encode())
    return digest.hexdigest()


def drop_stale(root: Path | None = None, modules: Sequence[str] = COMPILED_MODULES) -> bool:
    """Drop every cached compiled entry under ``root`` (default: this package) if a compiled
    module changed since the entries were made; whether it dropped them. Where the package is
    not writable nothing is dropped (numba then caches elsewhere, and an installed package's
    files change together)."""
    root = Path(__file__).parent if root is None else root
    stamp = sources_stamp(root, modules)
    path = root / STAMP
    try:
        if path.read_text(encoding="ascii") == stamp:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    try:
        for entry in [*root.rglob("__pycache__/*.nbi"), *root.rglob("__pycache__/*.nbc")]:
            entry.unlink(missing_ok=True)
        path.parent.mkdir(exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(stamp, encoding="ascii")
        os.replace(tmp, path)
    except OSError:
        return False
    return True
