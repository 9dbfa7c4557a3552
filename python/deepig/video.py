"""Episode pictures and animations (GIF through Pillow, video through OpenCV)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence, Union

import numpy as np

from deepig import _core
from deepig._checks import check_float

#: Frame rates the writers accept (frames per second).
MIN_FPS, MAX_FPS = 1e-3, 1000.0
#: The largest frame side (pixels), as for ``_core.write_video``.
MAX_FRAME_SIDE = 16384


def _check_frames(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
    """``frames`` as a non-empty list of (H, W, 3) uint8 arrays of one size."""
    if isinstance(frames, (str, bytes, np.ndarray)) or not isinstance(frames, Sequence):
        raise TypeError(
            f"frames must be a list of (H, W, 3) uint8 arrays, got {type(frames).__name__}"
        )
    if len(frames) == 0:
        raise ValueError("frames is empty")
    out = []
    for i, f in enumerate(frames):
        if not isinstance(f, np.ndarray) or f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
            what = (
                f"{f.dtype} array of shape {f.shape}"
                if isinstance(f, np.ndarray)
                else (type(f).__name__)
            )
            raise ValueError(f"frames[{i}] must be an (H, W, 3) uint8 array, got {what}")
        if not (1 <= f.shape[0] <= MAX_FRAME_SIDE and 1 <= f.shape[1] <= MAX_FRAME_SIDE):
            raise ValueError(
                f"frames[{i}] is {f.shape[0]} x {f.shape[1]}; H and W must be in "
                f"[1, {MAX_FRAME_SIDE}]"
            )
        if f.shape != frames[0].shape:
            raise ValueError(f"frames[{i}] is {f.shape}, frames[0] is {frames[0].shape}")
        out.append(f)
    return out


def _check_path(path: Union[str, Path], suffixes: Sequence[str]) -> Path:
    if not isinstance(path, (str, Path)):
        raise TypeError(f"path must be a str or a pathlib.Path, got {type(path).__name__}")
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ValueError(f"path must end in {' or '.join(suffixes)}, got {str(p)!r}")
    if p.is_dir():
        raise ValueError(f"path {str(p)!r} is a directory")
    return p


def save_gif(frames: Sequence[np.ndarray], path: Union[str, Path], fps: float = 8.0) -> Path:
    """Writes RGB uint8 frames (H, W, 3) as a looping animated GIF; returns the path."""
    from PIL import Image

    path = _check_path(path, (".gif",))
    fps = check_float("fps", fps, MIN_FPS, MAX_FPS)
    images = [Image.fromarray(f) for f in _check_frames(frames)]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=True,
    )
    return path


def save_video(frames: Sequence[np.ndarray], path: Union[str, Path], fps: float = 8.0) -> Path:
    """Writes RGB uint8 frames as a video with OpenCV (``.avi``: MJPG, ``.mp4``: mp4v)."""
    path = _check_path(path, (".avi", ".mp4"))
    fps = check_float("fps", fps, MIN_FPS, MAX_FPS)
    frames = _check_frames(frames)
    path.parent.mkdir(parents=True, exist_ok=True)
    _core.write_video(str(path), frames, fps)
    return path
