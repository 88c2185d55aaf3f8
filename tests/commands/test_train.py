"""``dmptamp train``: artifacts, config handling, atomic output, input errors."""

from pathlib import Path

import numpy as np
import pytest

from dmptamp.cli import main
from dmptamp.io import read_json, read_npz

QUICK = [
    "--no-progress",
    "--set",
    "library.rl_values=[0.3, 0.8]",
    "--set",
    "library.target_height=0.06",
    "--set",
    "policy.max_iter=30",
]


def test_train_writes_every_artifact(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "train"
    assert main(["train", "--out", str(out), "--seed", "1", *QUICK]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"policy.npz", "policy.json", "dataset.npz", "train.json", "shapes.png"} <= names
    summary = read_json(out / "train.json")
    assert set(summary["seconds"]) == {"demonstration", "pi2", "policy", "total"}
    assert len(summary["updates_per_run"]) == 2
    assert {"max_rc_error", "max_goal_error", "passed"} <= set(summary["quality"])
    ds = read_npz(out / "dataset.npz")
    assert ds["weights"].shape == (sum(summary["updates_per_run"]), 20)
    assert set(np.unique(ds["run"])) == {0, 1}
    assert ds["update"].min() == 1
    assert "updates per run" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".staging")]


def test_train_config_file_and_formulation(tmp_path: Path) -> None:
    cfg = tmp_path / "train.toml"
    cfg.write_text("[library]\nrl_values = [0.5]\ntarget_height = 0.04\n[policy]\nmax_iter = 10\n")
    out = tmp_path / "o"
    args = ["train", "--out", str(out), "--config", str(cfg), "--no-progress", "--no-plot"]
    assert main([*args, "--formulation", "ijspeert"]) == 0
    meta = read_json(out / "policy.json")
    assert meta["formulation"] == "ijspeert"
    assert meta["trained_rl"] == [0.5]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "pi2.sigma=-0.04"], "pi2.sigma must be > 0"),
        (["--formulation", "nope"], "available formulations: ijspeert, thesis"),
        (["--set", "pi2.nope=1"], "unknown key 'nope'"),
        (["--config", "/nonexistent.toml"], "config file not found"),
    ],
)
def test_train_input_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture, extra: list, message: str
) -> None:
    assert main(["train", "--out", str(tmp_path / "o"), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_failed_run_leaves_no_half_written_policy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import dmptamp.commands.train as cmd

    def boom(*_args: object) -> None:
        raise RuntimeError("killed while plotting")

    monkeypatch.setattr(cmd, "plot_shapes", boom)
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        main(["train", "--out", str(out), *QUICK])
    assert not (out / "policy.json").exists() and not (out / "policy.npz").exists()
