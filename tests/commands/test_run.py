"""``dmptamp run``: a small end-to-end run writes results.json and a self-contained report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dmptamp.cli import main


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory: pytest.TempPathFactory, monkeypatch_module: None) -> Path:
    """The default policy, trained once per session into the session's base temp dir."""
    from dmptamp.policy import default_policy
    from dmptamp.policy.default import cache_dir

    default_policy()
    return cache_dir()


@pytest.fixture(scope="module")
def monkeypatch_module(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    mp = pytest.MonkeyPatch()
    mp.setenv("DMPTAMP_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "dmptamp-cache"))
    yield
    mp.undo()


def test_run_standard_writes_results_and_report(policy_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(
        [
            "run",
            "--experiment",
            "generalize",
            "--tasks",
            "1",
            "--seed",
            "3",
            "--policy",
            str(policy_dir),
            "--out",
            str(out),
            "--move-duration",
            "1.0",
            "--no-progress",
        ]
    )
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    s = results["summary"]
    for key in (
        "tasks",
        "actions",
        "first_attempt_success",
        "succeeded",
        "pick",
        "place_obstacle",
        "place_free",
        "distinct_inputs",
        "distinct_place_obstacle_inputs",
        "rc_min",
        "rc_max",
        "online_compute_s",
        "task_planning_s",
    ):
        assert key in s
    assert s["tasks"] == 1 and s["actions"] == results["tasks"][0]["plan_length"]
    assert set(s["online_compute_s"]) >= {"median", "max"}
    task = results["tasks"][0]
    assert task["scene"]["cube_size"] != 0.04  # a generalisation draw
    for action in task["actions"]:
        assert {"status", "attempts", "stages_s", "pick", "place"} <= set(action)
        assert action["place"]["kind"] in ("place_free", "place_obstacle")
    html = (out / "report.html").read_text()
    assert "inputs_generalize.png" in html and (out / "inputs_generalize.png").exists()
    assert "http" not in html


SWAP = (
    '[grid]\nrows = 3\ncols = 3\n\n[start]\n"0,0" = "cube1"\n"0,1" = "cube2"\n\n'
    '[goal]\n"2,2" = "cube1"\n"0,0" = "cube2"\n'
)


def test_run_task_file(policy_dir: Path, tmp_path: Path) -> None:
    task_file = tmp_path / "swap.toml"
    task_file.write_text(SWAP, encoding="utf-8")
    out = tmp_path / "task"
    args = ["run", "--task", str(task_file), "--policy", str(policy_dir), "--out", str(out)]
    code = main([*args, "--move-duration", "1.0", "--no-progress"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert results["summary"]["tasks_succeeded"] == 1
    assert results["tasks"][0]["plan_length"] == 2


@pytest.mark.slow
def test_run_with_video(policy_dir: Path, tmp_path: Path) -> None:
    task_file = tmp_path / "swap.toml"
    task_file.write_text(SWAP, encoding="utf-8")
    out = tmp_path / "video"
    args = ["run", "--task", str(task_file), "--policy", str(policy_dir), "--out", str(out)]
    assert main([*args, "--video", "--move-duration", "1.0", "--no-progress"]) == 0
    assert (out / "video.mp4").stat().st_size > 10_000
    assert "video.mp4" in (out / "report.html").read_text()


def test_bad_input_exits_with_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--tasks", "0", "--out", str(tmp_path)]) == 2
    assert "--tasks" in capsys.readouterr().err
    assert main(["run", "--task", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert main(["run", "--policy", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2


def test_unsolvable_task_file_exits_1_and_says_so(
    policy_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task_file = tmp_path / "full.toml"
    cells = [(r, c) for r in range(2) for c in range(2)]
    start = "\n".join(f'"{r},{c}" = "cube{i + 1}"' for i, (r, c) in enumerate(cells))
    goal = '"0,0" = "cube2"\n"0,1" = "cube1"\n"1,0" = "cube3"\n"1,1" = "cube4"'
    task_file.write_text(f"[grid]\nrows = 2\ncols = 2\n\n[start]\n{start}\n\n[goal]\n{goal}\n")
    out = tmp_path / "full"
    args = ["run", "--task", str(task_file), "--policy", str(policy_dir), "--out", str(out)]
    assert main([*args, "--no-progress"]) == 1
    assert "no_plan" in capsys.readouterr().err
    results = json.loads((out / "results.json").read_text())
    assert results["tasks"][0]["status"] == "no_plan" and results["summary"]["actions"] == 0
