"""The compiled kernels' cache is dropped whole when any compiled module changes."""

from __future__ import annotations

import os
from pathlib import Path

import dmptamp
from dmptamp._kernel_cache import COMPILED_MODULES, STAMP, drop_stale

PACKAGE = Path(dmptamp.__file__).parent


def test_every_module_with_compiled_functions_is_stamped() -> None:
    """A new module with numba kernels must join the stamp (else a change to it would leave
    its callers' cached code stale)."""
    found = {
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if "numba.njit" in p.read_text(encoding="utf-8") and p.name != "_kernel_cache.py"
    }
    assert found == set(COMPILED_MODULES)


def test_a_changed_module_drops_every_cached_entry_once(tmp_path: Path) -> None:
    mods = ("a.py", "sub/b.py")
    (tmp_path / "sub" / "__pycache__").mkdir(parents=True)
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 1\n")
    cache = tmp_path / "sub" / "__pycache__"
    entries = [cache / n for n in ("b.f-1.py311.nbi", "b.f-1.py311.1.nbc")]
    for e in entries:
        e.write_bytes(b"cached")
    other = tmp_path / "sub" / "__pycache__" / "b.cpython-311.pyc"
    other.write_bytes(b"bytecode")
    assert drop_stale(tmp_path, mods)  # no stamp yet: dropped, stamp written
    assert not any(e.exists() for e in entries) and other.exists()
    assert (tmp_path / STAMP).exists()
    for e in entries:
        e.write_bytes(b"cached")
    assert not drop_stale(tmp_path, mods)  # nothing changed: kept
    assert all(e.exists() for e in entries)
    st = os.stat(tmp_path / "a.py")
    os.utime(tmp_path / "a.py", ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert drop_stale(tmp_path, mods)  # a.py changed: b's entries go too
    assert not any(e.exists() for e in entries)
