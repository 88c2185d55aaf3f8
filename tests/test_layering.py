"""The algorithm layers must not pull in the simulator or the plotting stack."""

import subprocess
import sys

import pytest

ALGORITHM_PACKAGES = [
    "dmptamp.dmp",
    "dmptamp.improve",
    "dmptamp.shapes",
    "dmptamp.policy",
    "dmptamp.symbolic",
    "dmptamp.config",
    "dmptamp.io",
    "dmptamp.errors",
]
HEAVY = ["mujoco", "matplotlib", "sklearn"]


@pytest.mark.parametrize("package", ALGORITHM_PACKAGES)
def test_algorithm_package_imports_no_heavy_modules(package: str) -> None:
    code = (
        "import importlib.util, sys\n"
        f"if importlib.util.find_spec({package!r}) is None: sys.exit(3)\n"
        f"import {package}\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode == 3:
        pytest.skip(f"{package} does not exist yet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "", f"{package} imported {proc.stdout.strip()}"
