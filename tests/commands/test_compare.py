"""``dmptamp compare``: usage errors exit 2 with one line; a tiny real run writes its files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dmptamp.cli import main


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--plan-lengths", "9-3"], "--plan-lengths"),
        (["--plan-lengths", "3-20"], "out of range"),
        (["--seeds", "0"], "--seeds"),
        (["--policy", "/nonexistent/policy"], "policy"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    args: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["compare", *args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not (tmp_path / "compare.json").exists()


def test_unknown_task_planning_mode_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--task-planning", "greedy"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A policy trained once by ``dmptamp train`` (the same code path as the default policy)."""
    out = tmp_path_factory.mktemp("policy")
    assert main(["train", "--out", str(out)]) == 0
    return out


def test_tiny_run_writes_json_and_png(tmp_path: Path, policy_dir: Path) -> None:
    out = tmp_path / "cmp"
    code = main(["compare", "--plan-lengths", "3", "--seeds", "1", "--policy", str(policy_dir),
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    data = json.loads((out / "compare.json").read_text())
    systems = {r["system"] for r in data["rows"]}
    assert systems == {"dmptamp", "dmptamp-optimal", "idtmp"}
    for row in data["rows"]:
        assert row["plan_length"] == 3
        for key in ("total_s", "task_s", "motion_s", "integration_s"):
            assert set(row[key]) == {"median", "min", "max"}
        assert 0.0 <= row["success_rate"] <= 1.0
    idtmp = next(r for r in data["rows"] if r["system"] == "idtmp")
    assert idtmp["smt_checks"]["median"] >= 3  # horizons 1..3 at least
    assert idtmp["motion_queries"]["median"] >= 6  # a pick and a place per move
    assert (out / "compare.png").read_bytes()[:4] == b"\x89PNG"
