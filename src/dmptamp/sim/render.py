"""Rendering output: PNG frames and MP4 videos (imageio + imageio-ffmpeg), written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_png(path: Path, image: np.ndarray) -> Path:
    """Write an RGB image (h, w, 3) uint8 to ``path`` atomically."""
    import imageio.v3 as iio

    from dmptamp.io import atomic_write_bytes

    return atomic_write_bytes(path, iio.imwrite("<bytes>", image, extension=".png"))


def write_mp4(path: Path, frames: list[np.ndarray], fps: int) -> Path:
    """Write RGB frames to an H.264 MP4 at ``fps`` atomically."""
    import imageio.v3 as iio

    from dmptamp.io import atomic_path

    with atomic_path(path) as tmp:
        iio.imwrite(
            tmp, np.stack(frames), extension=".mp4", fps=fps, codec="libx264", macro_block_size=8
        )
    return path
