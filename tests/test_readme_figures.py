"""scripts/readme_figures.py: the sentence on what dmptamp's shared part bounds."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "readme_figures.py"


def _module():
    spec = importlib.util.spec_from_file_location("readme_figures", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _row(system: str, n: int, task: float, motion: float, rest: float) -> dict:
    med = lambda x: {"median": x, "max": x, "min": x}  # noqa: E731
    return {
        "system": system,
        "plan_length": n,
        "task_s": med(task),
        "motion_s": med(motion),
        "integration_s": med(rest),
        "total_s": med(task + motion + rest),
    }


def test_the_bound_divides_the_classical_rows_time_by_dmptamps_planning_and_rest() -> None:
    figures = _module()
    compare = {
        "rows": [
            _row("dmptamp", 8, 0.001, 0.004, 0.006),
            _row("classical", 8, 0.001, 0.200, 0.009),  # 0.210 s over 0.007 s: 30x
            _row("classical", 5, 0.001, 0.100, 0.005),
        ]
    }
    line = figures.shared_part_line(compare)[0]
    assert "at most 30× slower" in line
    assert "task planning 1.0 ms, motion generation 4.0 ms, the rest" in line
    assert "classical row's rest is 9.0 ms" in line
    assert figures.shared_part_line(compare, plan_length=5) == []  # no dmptamp row at 5
    assert figures.shared_part_line({"rows": compare["rows"][:1]}) == []
