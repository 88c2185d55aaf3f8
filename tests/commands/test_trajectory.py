"""``dmptamp trajectory``: JSON and table output, one-line errors with exit code 2."""

import json
from pathlib import Path

import numpy as np
import pytest

from dmptamp.cli import main


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("traj") / "policy"
    args = ["train", "--out", str(out), "--no-progress", "--no-plot"]
    args += ["--set", "library.rl_values=[0.4, 1.0]", "--set", "policy.max_iter=40"]
    assert main(args) == 0
    return out


def test_json_output(policy_dir: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["trajectory", "--policy", str(policy_dir), "--rc", "0.3", "--rl", "0.4"]
    assert main([*args, "--start", "0.4,0,0.02", "--goal", "0.5,0.15,0.02", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    ys = np.array(data["ys"])
    assert ys.shape == (200, 3)
    assert ys[0] == pytest.approx([0.4, 0.0, 0.02])
    assert abs(data["rc"] - 0.3) <= 0.02 and data["d_g"] < 0.005
    assert {"rl", "d_h", "length"} <= set(data)


def test_table_output(policy_dir: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["trajectory", "--policy", str(policy_dir), "--rc", "0.5", "--rl", "1"]
    assert main([*args, "--start", "0,0,0", "--goal", "0,0.2,0.1"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith("#")]
    assert len(lines) == 200


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--rc", "1.5", "--rl", "0.4"], "outside the trained range"),
        (["--rc", "0.3", "--rl", "0.5"], "not a trained value; trained: 0.4, 1"),
        (["--rc", "0.3", "--rl", "0.4", "--goal", "0.4,0,0.3"], "coincide horizontally"),
    ],
)
def test_bad_input(
    policy_dir: Path, capsys: pytest.CaptureFixture, extra: list, message: str
) -> None:
    args = ["trajectory", "--policy", str(policy_dir), "--start", "0.4,0,0", *extra]
    if "--goal" not in extra:
        args += ["--goal", "0.5,0.1,0"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_malformed_point(policy_dir: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["trajectory", "--policy", str(policy_dir), "--rc", "0.3", "--rl", "0.4"]
    with pytest.raises(SystemExit) as info:  # argparse usage error: exit 2, one line
        main([*args, "--start", "0,0,0", "--goal", "1,2"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "expected x,y,z" in err and len(err.splitlines()) == 1


def test_missing_policy(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["trajectory", "--policy", str(tmp_path / "none"), "--rc", "0.3", "--rl", "0.4"]
    assert main([*args, "--start", "0,0,0", "--goal", "0.1,0,0"]) == 2
    assert "no policy at" in capsys.readouterr().err
