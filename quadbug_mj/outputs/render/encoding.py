"""Video files: frames to an MP4 (H.264, yuv420p), never half-written, and read back.

Through mediapy with the ffmpeg binary that imageio-ffmpeg ships (no system ffmpeg
needed); read back with imageio-ffmpeg's reader (mediapy's does not work with that
build: the field notes).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadbug_mj.errors import RenderError

__all__ = ["VideoStats", "write_video", "read_video_info"]


@dataclass(frozen=True)
class VideoStats:
    """What :func:`render_video` wrote and how long it took."""

    path: Path
    frames: int
    width: int
    height: int
    fps: float
    render_s: float  # scene update + rendering + pixel read-back
    encode_s: float  # handing frames to ffmpeg + waiting for it to finish
    wall_s: float
    jobs: int = 1    # processes that rendered the frames (1: this one)
    workers: tuple = ()  # with jobs > 1: each worker's frames, setup_s, wall_s, cpu_s

    @property
    def render_fps(self) -> float:
        return self.frames / self.render_s if self.render_s > 0 else math.inf

    @property
    def encode_fps(self) -> float:
        return self.frames / self.encode_s if self.encode_s > 0 else math.inf

    @property
    def fps_total(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "frames": self.frames, "width": self.width,
                "height": self.height, "fps": self.fps, "render_s": self.render_s,
                "encode_s": self.encode_s, "wall_s": self.wall_s,
                "render_fps": self.render_fps, "frames_per_second_total": self.fps_total,
                "jobs": self.jobs, "workers": [dict(w) for w in self.workers]}



def _ffmpeg() -> str:
    import imageio_ffmpeg
    import mediapy
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(exe)
    return exe



def write_video(frames, path: str | Path, *, fps: float, shape: tuple[int, int],
                crf: int = 23, preset: str = "ultrafast", count: int | None = None,
                progress: bool = False, desc: str = "video") -> tuple[int, float, float]:
    """Encode an iterable of (h, w, 3) uint8 frames to an MP4 at ``path``.

    Writes to a temporary file beside ``path`` and renames it only when ffmpeg
    finished and the file holds ``count`` frames (if given), so ``path`` is
    never a half-written video.

    Returns:
        (frames written, seconds producing frames, seconds encoding).

    Raises:
        RenderError: the encoder failed or the file is incomplete.
    """
    import mediapy
    from tqdm import tqdm

    _ffmpeg()
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    n = 0
    t_produce = t_encode = 0.0
    bar = tqdm(total=count, desc=desc, unit="frame", disable=not progress, leave=False)
    produce_error: BaseException | None = None
    try:
        writer = mediapy.VideoWriter(tmp, shape=shape, fps=fps, codec="h264", crf=crf,
                                     ffmpeg_args=["-preset", preset])
        with writer:
            it = iter(frames)
            while True:
                t0 = time.perf_counter()
                try:
                    img = next(it)
                except StopIteration:
                    t_produce += time.perf_counter() - t0
                    break
                except BaseException as exc:  # the frames failed: that is the error, not the encoder's
                    produce_error = exc
                    break
                t1 = time.perf_counter()
                writer.add_image(img)
                t2 = time.perf_counter()
                t_produce += t1 - t0
                t_encode += t2 - t1
                n += 1
                bar.update(1)
            t3 = time.perf_counter()
        t_encode += time.perf_counter() - t3  # closing waits for ffmpeg to finish
    except RenderError:
        _remove(tmp)
        raise produce_error or sys.exc_info()[1]
    except (RuntimeError, OSError, ValueError) as exc:
        _remove(tmp)
        if produce_error is not None:  # ffmpeg complaining about the frames that never came
            raise produce_error from None
        raise RenderError(f"encoding {path} failed: {' '.join(str(exc).split())[:400]}") from exc
    finally:
        bar.close()
    if produce_error is not None:
        _remove(tmp)
        raise produce_error
    if not tmp.is_file() or tmp.stat().st_size == 0:
        _remove(tmp)
        raise RenderError(f"encoding {path} failed: ffmpeg wrote no file")
    if count is not None and n != count:
        _remove(tmp)
        raise RenderError(f"encoding {path}: {n} frames written, {count} expected")
    os.replace(tmp, path)
    return n, t_produce, t_encode



def _remove(p: Path) -> None:
    try:
        p.unlink()
    except FileNotFoundError:
        pass



def read_video_info(path: str | Path) -> dict[str, Any]:
    """(frames, size, fps) of a video, read back with imageio-ffmpeg (mediapy's
    reader does not work with imageio-ffmpeg's ffmpeg build, field notes)."""
    import imageio_ffmpeg
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = gen.__next__()
    n = sum(1 for _ in gen)
    return {"frames": n, "size": tuple(meta["size"]), "fps": float(meta["fps"])}



