"""Shared fixtures. Offscreen rendering uses EGL unless the environment says otherwise."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
