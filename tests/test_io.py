"""Atomic artifact writing: a failed write never replaces a good file."""

from pathlib import Path

import numpy as np
import pytest

from dmptamp.errors import ArtifactError
from dmptamp.io import atomic_directory, atomic_path, read_json, read_npz, write_json, write_npz


def test_json_and_npz_round_trip(tmp_path: Path) -> None:
    write_json(tmp_path / "a.json", {"x": np.float64(1.5), "ys": np.arange(3)})
    assert read_json(tmp_path / "a.json") == {"x": 1.5, "ys": [0, 1, 2]}
    write_npz(tmp_path / "a.npz", {"w": np.eye(2)})
    np.testing.assert_array_equal(read_npz(tmp_path / "a.npz")["w"], np.eye(2))


def test_truncated_or_missing_artifacts_raise_artifact_errors(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "a.npz", {"w": np.arange(100.0)})
    path.write_bytes(path.read_bytes()[:50])
    with pytest.raises(ArtifactError, match="not a readable NPZ"):
        read_npz(path)
    with pytest.raises(ArtifactError, match="not found"):
        read_json(tmp_path / "none.json")
    (tmp_path / "b.json").write_text("{")
    with pytest.raises(ArtifactError, match="not valid JSON"):
        read_json(tmp_path / "b.json")


def test_failed_directory_write_keeps_earlier_results(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with atomic_directory(out) as stage:
        (stage / "policy.json").write_text("good")
    with pytest.raises(RuntimeError), atomic_directory(out) as stage:
        (stage / "policy.json").write_text("half")
        raise RuntimeError("killed")
    assert (out / "policy.json").read_text() == "good"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging left behind


def test_unserialisable_json_leaves_no_file(tmp_path: Path) -> None:
    with pytest.raises(TypeError):
        write_json(tmp_path / "x.json", {"f": object()})
    assert not (tmp_path / "x.json").exists()


def test_written_files_get_the_ordinary_mode(tmp_path: Path) -> None:
    path = write_json(tmp_path / "m.json", {})
    plain = tmp_path / "plain"
    plain.write_text("")
    assert path.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777


def test_atomic_path_renames_on_success_and_cleans_up_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "video.mp4"
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"frames")
    assert target.read_bytes() == b"frames"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("ffmpeg died")
    assert target.read_bytes() == b"frames"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]
