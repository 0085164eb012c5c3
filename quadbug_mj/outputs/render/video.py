"""A finished flight's MP4: its frames drawn here or in worker processes, then encoded.

:func:`render_video` is the one entry point (:mod:`quadbug_mj.outputs.render`'s module
doc says what the video shows).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from quadbug_mj.outputs.render.encoding import VideoStats, write_video
from quadbug_mj.outputs.render.parallel import check_jobs, render_video_parallel
from quadbug_mj.outputs.render.scene import FlightRenderer, VideoSettings, frame_indices

__all__ = ["render_video"]


def render_video(result, world, path: str | Path,
                 settings: VideoSettings = VideoSettings(), *, jobs: int = 1) -> VideoStats:
    """Render ``result`` (flown in ``world``) to an MP4 at ``path`` (module doc).

    ``jobs`` > 1: the frames are drawn by that many worker processes and
    streamed in order into the one encoder (:mod:`.parallel`);
    the frames are the same, bit for bit. 1: all in this process.

    Raises:
        RenderError: no OpenGL backend, a worker failed, or the encoder failed
            (``path`` is then not written).
        ValueError: ``jobs`` is not a whole number >= 1.
    """
    if check_jobs(jobs) > 1:
        return render_video_parallel(result, world, path, settings, jobs)
    t0 = time.perf_counter()
    with FlightRenderer(result, world, settings) as fr:
        idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
        buf = np.empty((fr.height, 2 * fr.half_width, 3), np.uint8)

        def frames():
            for k in idx:
                yield fr.frame(int(k), out=buf)

        n, t_render, t_encode = write_video(
            frames(), path, fps=settings.fps, shape=(fr.height, 2 * fr.half_width),
            crf=settings.crf, preset=settings.preset, count=len(idx),
            progress=settings.progress, desc="render")
    return VideoStats(path=Path(path), frames=n, width=2 * fr.half_width, height=fr.height,
                      fps=settings.fps, render_s=t_render, encode_s=t_encode,
                      wall_s=time.perf_counter() - t0)



