"""Rendering output: PNG frames and MP4 videos (imageio + imageio-ffmpeg), written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


def _tmp_path(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def write_png(path: Path, image: np.ndarray) -> Path:
    """Write an RGB image (h, w, 3) uint8 to ``path`` atomically."""
    import imageio.v3 as iio

    from dmptamp.io import atomic_write_bytes

    return atomic_write_bytes(path, iio.imwrite("<bytes>", image, extension=".png"))


def write_mp4(path: Path, frames: list[np.ndarray], fps: int) -> Path:
    """Write RGB frames to an H.264 MP4 at ``fps`` atomically."""
    import imageio.v3 as iio

    tmp = _tmp_path(path)
    try:
        iio.imwrite(
            tmp, np.stack(frames), extension=".mp4", fps=fps, codec="libx264", macro_block_size=8
        )
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
