"""Work off the flight's critical path: video frames and figures in worker processes.

A finished flight's video is a replay (:mod:`quadbug_mj.outputs.render`, :mod:`.scene`): every frame is
a function of the recorded 12-state of one control period, plus the chase
camera's pose, which is smoothed from frame to frame. So frames can be drawn in
any order, by any process, once the chase poses are known:

* :func:`render_video_parallel` renders with this process and ``jobs - 1``
  worker processes (``spawn``:
  a forked EGL context is not usable in the child, and a fork of a process
  that holds one is undefined behaviour). Each gets the pickled flight, a
  :class:`ReplayWorld` (the compiled ``MjModel``, pickled by MuJoCo's own
  binary model format, so the worker's model is the parent's bit for bit, plus
  the ids the renderer reads) and the video settings; builds its own
  :class:`~quadbug_mj.outputs.render.FlightRenderer` and GL context; computes the chase
  poses of all frames (:meth:`FlightRenderer.chase_poses`: ``mj_forward`` and
  a few ``mj_ray`` a frame, no drawing) and renders its frames.
* Frames are dealt in blocks of :data:`BLOCK_FRAMES` consecutive frames,
  round robin (block b to worker b mod jobs): contiguous work for each worker,
  while the one encoder, fed in frame order by this process, never waits for a
  worker that is a whole half video ahead (which would need half a video of
  frames in memory). Each worker keeps at most :data:`LOOKAHEAD_FRAMES`
  finished frames queued; the pipe to this process carries raw RGB bytes.
* The parent streams the frames into one ffmpeg (x264) as they arrive
  (:func:`~quadbug_mj.outputs.render.write_video`): the file is renamed into place only
  when every frame arrived and ffmpeg finished, so a worker failure (a GL error,
  a crash, a frame missing) raises :class:`~quadbug_mj.errors.RenderError`
  naming the worker and leaves no video behind.

:class:`FigureJob` draws a flight's figures (:func:`quadbug_mj.outputs.plots.flight_figures`)
in one more process while the frames are rendered.

With ``jobs = 1`` nothing here is used: everything stays in the calling process.
:func:`default_jobs` is the number of cores this process may run on
(``os.sched_getaffinity``), so ``taskset -c 0 quadbug fly ...`` renders serially.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
import pickle
import queue
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadbug_mj.errors import RenderError

__all__ = ["BLOCK_FRAMES", "LOOKAHEAD_FRAMES", "default_jobs", "check_jobs", "sigint_blocked", "ReplayWorld",
           "RenderPool", "render_video_parallel", "frame_owner", "FigureJob"]

#: consecutive frames a worker renders at a time (frame j belongs to worker (j // BLOCK_FRAMES) mod jobs)
BLOCK_FRAMES = 8
#: finished frames a worker may hold queued for the encoder (640 x 480: 0.9 MB each)
LOOKAHEAD_FRAMES = 2 * BLOCK_FRAMES
_ERROR = b"\x00"  # first byte of a worker's error message (a frame is >= 3072 bytes: never confused)
_DONE = b"\x01"   # first byte of a worker's closing statistics
_POLL_S = 0.5


def default_jobs() -> int:
    """The number of cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def check_jobs(jobs: Any) -> int:
    """``jobs`` as an int >= 1; ValueError naming the value and the fix otherwise."""
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be a whole number of processes >= 1, got {jobs!r} "
                         f"(this machine: {default_jobs()} cores available)")
    return int(jobs)


def frame_owner(frame: int, jobs: int) -> int:
    """The worker that renders video frame ``frame`` (module doc)."""
    return (frame // BLOCK_FRAMES) % jobs


@dataclass(frozen=True)
class _MapExtent:
    """The part of a MapSpec the renderer reads (the top view's extent)."""

    name: str
    area_xy: tuple | None
    bounds: tuple | None


@dataclass(frozen=True)
class ReplayWorld:
    """What :class:`~quadbug_mj.outputs.render.FlightRenderer` reads of a
    :class:`~quadbug_mj.sim.world.World`, picklable: the compiled model and the ids.
    The renderer works on a copy of the model, so sharing it is safe."""

    model: Any  # mujoco.MjModel (pickles through MuJoCo's binary model format)
    map_spec: _MapExtent
    ir_site_ids: tuple
    sensor_range_m: float
    qpos_adr: int
    qvel_adr: int
    vehicle_body_id: int
    vehicle_prefix: str

    @classmethod
    def from_world(cls, world) -> ReplayWorld:
        spec = world.map_spec
        area = getattr(spec, "area_xy", None)
        bounds = getattr(spec, "bounds", None)
        return cls(model=world.model,
                   map_spec=_MapExtent(str(getattr(spec, "name", "")),
                                       None if area is None else tuple(float(v) for v in area),
                                       None if bounds is None else tuple(float(v) for v in bounds)),
                   ir_site_ids=tuple(int(i) for i in np.asarray(world.ir_site_ids).ravel()),
                   sensor_range_m=float(world.sensor_range_m), qpos_adr=int(world.qpos_adr),
                   qvel_adr=int(world.qvel_adr), vehicle_body_id=int(world.vehicle_body_id),
                   vehicle_prefix=str(world.vehicle_prefix))


@contextlib.contextmanager
def sigint_blocked():
    """SIGINT blocked in this thread while processes are started inside: they
    inherit the mask (through fork and exec), so a Ctrl-C while they are still
    importing cannot print a traceback from them; here it stays pending and is
    delivered when the block ends. The parent stops its workers on Ctrl-C."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _context():
    # spawn, not fork: EGL/Mesa state does not survive a fork (module doc); not
    # forkserver either, whose server would be forked from this process's imports
    return multiprocessing.get_context("spawn")


# -- the render worker -------------------------------------------------------------
def _render_worker(worker: int, jobs: int, conn) -> None:
    """Render worker ``worker``'s frames and send them down ``conn`` in order.
    The imports come first, then the flight is awaited on ``conn``: a worker
    started before the flight is ready when it ends (:class:`RenderPool`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        from quadbug_mj.mission import flight  # noqa: F401 - what unpickling the result imports
        from quadbug_mj.outputs.render.scene import FlightRenderer, frame_indices

        try:
            payload = conn.recv_bytes()
        except EOFError:  # the parent gave up before sending the flight (it failed or was interrupted)
            raise _ParentGone from None
        t_wait = time.perf_counter()
        result, world, settings = pickle.loads(payload)
        idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
        mine = [j for j in range(len(idx)) if frame_owner(j, jobs) == worker]  # worker 0: the parent
        with FlightRenderer(result, world, settings) as fr:
            poses = fr.chase_poses(idx)
            t_setup = time.perf_counter() - t_wait
            _render_and_send(fr, idx, poses, mine, conn)
        stats = {"worker": worker, "frames": len(mine), "start_s": t_wait - t0, "setup_s": t_setup,
                 "render_s": time.perf_counter() - t_wait - t_setup, "cpu_s": time.process_time() - c0}
        conn.send_bytes(_DONE + json.dumps(stats).encode())
    except _ParentGone:
        pass
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises
        text = " ".join(f"{type(exc).__name__}: {exc}".split())[:900]
        try:
            conn.send_bytes(_ERROR + text.encode("utf-8", "replace"))
        except OSError:
            pass
    finally:
        conn.close()


class _ParentGone(Exception):
    pass


def _render_and_send(fr, idx, poses, mine, conn) -> None:
    """Render the frames ``mine`` while a thread sends finished ones (at most
    LOOKAHEAD_FRAMES queued): the pipe write of one frame overlaps the drawing of
    the next, and the parent may fall behind by a block without stalling us."""
    shape = (fr.height, fr.width, 3)
    free: queue.Queue = queue.Queue()
    for _ in range(LOOKAHEAD_FRAMES + 1):
        free.put(np.empty(shape, np.uint8))
    full: queue.Queue = queue.Queue()
    failed = threading.Event()

    def sender() -> None:
        while True:
            buf = full.get()
            if buf is None:
                return
            if not failed.is_set():
                try:
                    conn.send_bytes(buf.reshape(-1))  # 1-D: send_bytes counts the first axis
                except OSError:  # the parent stopped reading (it failed or was interrupted)
                    failed.set()
            free.put(buf)

    th = threading.Thread(target=sender, name="frame-sender", daemon=True)
    th.start()
    try:
        for j in mine:
            buf = free.get()
            if failed.is_set():
                raise _ParentGone
            fr.frame(int(idx[j]), out=buf, pose=poses[j])
            full.put(buf)
    finally:
        full.put(None)
        th.join()
    if failed.is_set():
        raise _ParentGone


# -- the parent ----------------------------------------------------------------------
@dataclass
class _Workers:
    procs: list
    conns: list

    def stop(self) -> None:
        """Close the pipes and stop the processes (index 0 is this process: None)."""
        for c in self.conns:
            try:
                if c is not None:
                    c.close()
            except OSError:
                pass
        for p in self.procs:
            if p is not None and p.is_alive():
                p.terminate()
        for p in self.procs:
            if p is None:
                continue
            p.join(timeout=5.0)
            if p.is_alive():  # pragma: no cover - terminate ignored
                p.kill()
                p.join()


def _receive(workers: _Workers, w: int, buf: bytearray, what: str) -> int:
    """One message from worker ``w`` into ``buf`` (its length); RenderError if
    the worker died or reported an error."""
    conn, proc = workers.conns[w], workers.procs[w]
    while not conn.poll(_POLL_S):
        if not proc.is_alive() and not conn.poll(0):
            raise RenderError(f"render worker {w} of {len(workers.procs)} stopped (exit code "
                              f"{proc.exitcode}) before {what}; try --jobs 1")
    try:
        n = conn.recv_bytes_into(buf)
    except EOFError:
        proc.join(timeout=2.0)
        raise RenderError(f"render worker {w} of {len(workers.procs)} stopped (exit code "
                          f"{proc.exitcode}) before {what}; try --jobs 1") from None
    if n < len(buf) and buf[0:1] == _ERROR:  # a frame fills buf; messages are shorter
        msg = bytes(buf[1:n]).decode("utf-8", "replace")
        raise RenderError(f"render worker {w} of {len(workers.procs)} failed: {msg}")
    return n


class RenderPool:
    """``jobs`` renderers: this process and ``jobs - 1`` workers, started at once
    (spawn and imports take most of a second of CPU each), given the flight later
    by :meth:`render`: started before the flight, they are ready when it ends.
    This process renders its own blocks (worker 0) between handing frames to the
    encoder: one process fewer to start, and its frames cross no pipe. Use once;
    :meth:`close` (or the ``with`` block) stops the workers."""

    def __init__(self, jobs: int) -> None:
        self.jobs = check_jobs(jobs)
        ctx = _context()
        self._workers = _Workers([None], [None])
        try:
            for w in range(1, self.jobs):
                mine, theirs = ctx.Pipe(duplex=True)
                p = ctx.Process(target=_render_worker, args=(w, self.jobs, theirs),
                                name=f"quadbug-render-{w}", daemon=True)
                with sigint_blocked():
                    p.start()
                theirs.close()  # ours: so a dead worker reads as EOF
                self._workers.procs.append(p)
                self._workers.conns.append(mine)
        except BaseException:
            self._workers.stop()
            raise

    def render(self, result, world, path: str | Path, settings):
        """:func:`quadbug_mj.outputs.render.render_video` with this pool's workers (module doc)."""
        from quadbug_mj.outputs.render.encoding import VideoStats, write_video
        from quadbug_mj.outputs.render.scene import FlightRenderer, frame_indices

        t0, c0 = time.perf_counter(), time.process_time()
        workers, jobs = self._workers, self.jobs
        idx = frame_indices(len(result.times_s), result.sample_time_s, settings.fps)
        worker_settings = type(settings)(**{**settings.__dict__, "progress": False})
        shape = (settings.height, 2 * (settings.width // 2))
        frame_bytes = shape[0] * shape[1] * 3
        tmp = Path(path).with_name(f".{Path(path).stem}.partial{Path(path).suffix}")
        fr = None
        try:
            if jobs > 1:
                payload = pickle.dumps((result, ReplayWorld.from_world(world), worker_settings),
                                       protocol=pickle.HIGHEST_PROTOCOL)
            for w in range(1, jobs):
                try:
                    workers.conns[w].send_bytes(payload)
                except OSError:
                    _receive(workers, w, bytearray(frame_bytes), "the flight was sent")  # its error
                    raise RenderError(f"render worker {w} of {jobs} stopped before the flight was "
                                      "sent; try --jobs 1") from None
            fr = FlightRenderer(result, world, worker_settings)
            poses = fr.chase_poses(idx)
            t_setup = time.perf_counter() - t0
            buf = bytearray(frame_bytes)
            img = np.frombuffer(buf, np.uint8).reshape(shape[0], shape[1], 3)
            own = {"worker": 0, "frames": 0, "start_s": 0.0, "setup_s": t_setup, "render_s": 0.0}

            def frames():
                for j in range(len(idx)):
                    w = frame_owner(j, jobs)
                    if w == 0:
                        t = time.perf_counter()
                        fr.frame(int(idx[j]), out=img, pose=poses[j])
                        own["render_s"] += time.perf_counter() - t
                        own["frames"] += 1
                        yield img
                        continue
                    n = _receive(workers, w, buf, f"frame {j} of {len(idx)}")
                    if n != frame_bytes:
                        raise RenderError(f"render worker {w} sent {n} bytes for frame {j}, "
                                          f"{frame_bytes} expected")
                    yield img

            n, t_render, t_encode = write_video(
                frames(), path, fps=settings.fps, shape=shape, crf=settings.crf, preset=settings.preset,
                count=len(idx), progress=settings.progress, desc=f"render x{jobs}")
            stats = [{**own, "cpu_s": time.process_time() - c0}]
            for w in range(1, jobs):
                m = _receive(workers, w, buf, "its statistics")
                if buf[0:1] == _DONE:
                    stats.append(json.loads(bytes(buf[1:m]).decode()))
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        finally:
            if fr is not None:
                fr.close()
            self.close()
        return VideoStats(path=Path(path), frames=n, width=shape[1], height=shape[0], fps=settings.fps,
                          render_s=t_render, encode_s=t_encode, wall_s=time.perf_counter() - t0,
                          jobs=jobs, workers=tuple(stats))

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        self._workers.stop()

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_video_parallel(result, world, path: str | Path, settings, jobs: int):
    """:func:`quadbug_mj.outputs.render.render_video` with the frames drawn by ``jobs``
    processes, this one and ``jobs - 1`` workers (module doc); the same frames,
    bit for bit.

    Returns:
        :class:`~quadbug_mj.outputs.render.VideoStats`; ``render_s`` is the time this
        process waited for frames, ``workers`` the workers' own timings.

    Raises:
        RenderError: a worker failed or died, or the encoder failed; ``path`` is
            then not written.
    """
    from quadbug_mj.outputs.render.scene import frame_indices

    n = len(frame_indices(len(result.times_s), result.sample_time_s, settings.fps))
    jobs = min(check_jobs(jobs), max(1, math.ceil(n / BLOCK_FRAMES)))  # no idle workers
    with RenderPool(jobs) as pool:
        return pool.render(result, world, path, settings)


# -- figures beside the video ---------------------------------------------------------
def _figures_worker(conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        from quadbug_mj.mission import flight  # noqa: F401 - before the flight arrives
        from quadbug_mj.outputs import plots  # noqa: F401

        try:
            payload = conn.recv_bytes()
        except EOFError:
            return  # the parent gave up before the flight ended
        t0 = time.perf_counter()
        result, map_spec, out_dir = pickle.loads(payload)
        files = {k: p.name for k, p in plots.flight_figures(result, map_spec, Path(out_dir)).items()}
        conn.send(("ok", files, time.perf_counter() - t0))
    except BaseException as exc:  # noqa: BLE001 - the parent reports it
        conn.send(("error", " ".join(f"{type(exc).__name__}: {exc}".split())[:900], 0.0))
    finally:
        conn.close()


class FigureJob:
    """A flight's three figures drawn in a worker process (``spawn``): started
    at once (it imports matplotlib meanwhile), given the flight by :meth:`draw`;
    :meth:`result` waits for the files.

    Raises (from :meth:`draw` and :meth:`result`): RuntimeError naming the
    failure (the caller records it as an incomplete output, as for figures
    drawn in-process)."""

    def __init__(self) -> None:
        ctx = _context()
        self._recv, theirs = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(target=_figures_worker, args=(theirs,), name="quadbug-figures", daemon=True)
        with sigint_blocked():
            self._proc.start()
        theirs.close()
        self.seconds = math.nan

    def draw(self, result, map_spec, out_dir: str | Path) -> None:
        """Send the flight: the figures are drawn while this process goes on."""
        try:
            self._recv.send_bytes(pickle.dumps((result, map_spec, str(out_dir)),
                                               protocol=pickle.HIGHEST_PROTOCOL))
        except OSError as exc:
            self.close()
            raise RuntimeError(f"the figure process stopped (exit code {self._proc.exitcode})") from exc

    def result(self) -> dict[str, str]:
        """{figure: file name}, once drawn."""
        try:
            while not self._recv.poll(_POLL_S):
                if not self._proc.is_alive() and not self._recv.poll(0):
                    raise RuntimeError(f"the figure process stopped (exit code {self._proc.exitcode})")
            try:
                status, value, seconds = self._recv.recv()
            except EOFError:
                raise RuntimeError("the figure process stopped before drawing the figures") from None
            if status != "ok":
                raise RuntimeError(value)
            self.seconds = seconds
            return value
        finally:
            self.close()

    def close(self) -> None:
        """Stop the process (idempotent)."""
        self._recv.close()
        if self._proc.is_alive():
            self._proc.join(timeout=1.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
