"""Layering: the algorithm packages pull in neither the simulator nor plotting nor training code,
and dmptamp's own imports point only downwards.

Each package is imported in a fresh interpreter, so what another test imported cannot hide it.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ALGORITHMS = [
    "dmptamp.dmp",
    "dmptamp.improve",
    "dmptamp.shapes",
    "dmptamp.policy",
    "dmptamp.symbolic",
    "dmptamp.timing",
    "dmptamp.config",
    "dmptamp.io",
    "dmptamp.stats",
    "dmptamp.errors",
]
# the simulator and the executive may import mujoco, but never plotting or the network's trainer
ONLINE = ["dmptamp.sim", "dmptamp.tamp", "dmptamp.baselines"]


def _imported(package: str, candidates: list[str]) -> list[str]:
    code = f"import sys, {package}\nprint(','.join(m for m in {candidates!r} if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return [m for m in proc.stdout.strip().split(",") if m]


@pytest.mark.parametrize("package", ALGORITHMS)
def test_algorithm_package_imports_no_simulator_plotting_or_trainer(package: str) -> None:
    assert _imported(package, ["mujoco", "matplotlib", "sklearn"]) == []


@pytest.mark.parametrize("package", ONLINE)
def test_online_packages_import_no_plotting_or_trainer(package: str) -> None:
    assert _imported(package, ["matplotlib", "sklearn"]) == []


#: dmptamp's layers, bottom up: a module imports only from its own layer or below (design.md's
#: package layout; docs/design.md and the README's Layout say the same).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "config", "io", "geometry", "stats", "_kernel_cache"),
    ("dmp", "improve", "shapes", "policy", "symbolic", "timing"),
    ("sim",),
    ("tamp", "baselines"),
    ("bench", "report", "commands", "cli", "__main__"),
)
SRC = Path(__file__).resolve().parents[1] / "src" / "dmptamp"


def _layer(part: str) -> int:
    for i, names in enumerate(LAYERS):
        if part in names:
            return i
    raise AssertionError(f"dmptamp.{part} is in no layer of LAYERS; add it")


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every dmptamp module a file imports (inside functions and TYPE_CHECKING blocks too)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(SRC.parent).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the file's package
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            if name == "dmptamp" and [a.name for a in node.names] == ["__version__"]:
                continue  # the version is set in one place, the package root
            out.append((node.lineno, name))
    return [(line, name) for line, name in out if name.split(".")[0] == "dmptamp"]


def test_dmptamp_imports_only_downwards() -> None:
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        if rel.parts == ("__init__.py",):
            continue  # the package facade re-exports from every layer, lazily
        own = _layer(rel.parts[0].removesuffix(".py"))
        for line, name in _imports(path):
            parts = name.split(".")
            if len(parts) < 2:
                bad.append(f"{rel}:{line} imports the dmptamp facade")
                continue
            target = _layer(parts[1])
            if target > own:
                bad.append(f"{rel}:{line} imports {name} (layer {target} above {own})")
    assert not bad, "\n".join(bad)


def test_import_dmptamp_is_light_and_exports_the_main_nouns() -> None:
    assert _imported("dmptamp", ["mujoco", "matplotlib", "sklearn", "unified_planning"]) == []
    import dmptamp

    for name in dmptamp.__all__:
        assert getattr(dmptamp, name) is not None
    for noun in ("DmpTampSolver", "World", "Task", "default_policy", "run_experiment"):
        assert noun in dmptamp.__all__


def test_the_facade_lists_exactly_what_it_exports() -> None:
    import dmptamp

    assert set(dmptamp.__all__) == {"__version__", *dmptamp._EXPORTS}


#: the structure's bar: one concept per module, none of them longer than this
MAX_MODULE_LINES = 700


def test_no_module_is_longer_than_the_bar() -> None:
    long = [
        f"{path.relative_to(SRC)}: {n} lines"
        for path in sorted(SRC.rglob("*.py"))
        if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES
    ]
    assert not long, f"split by concept (at most {MAX_MODULE_LINES} lines): " + ", ".join(long)
