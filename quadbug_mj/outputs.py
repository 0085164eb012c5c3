"""Output folders a user can trust: checked paths, one run at a time, no leftovers.

The command line writes a flight's files into one folder (``--out``) and
optionally a copy of ``result.json`` elsewhere (``--json``). This module holds
the rules for those paths, applied before anything is flown:

* an output file that exists must be a regular file, not a symbolic link, FIFO,
  device or folder: such a path is refused (writing would replace the link with a
  plain file, block on a FIFO, or, as root, replace a device node). Links are
  refused rather than written through, so a run never writes outside the paths
  it names;
* a folder is locked for the run (``fcntl.flock`` on ``<folder>/.quadbug.lock``,
  released when the run ends, also when the process dies): a second run into a
  folder in use is refused, naming the other run's process id;
* files of the project's own names that an earlier run left there and this run
  did not write again (e.g. ``video.mp4`` beside a ``--no-video`` result) are
  removed at the end, and the run says so; any other file is kept and reported;
* an interrupted run (Ctrl-C) removes the temporaries (``.*.partial*``) and the
  files it had written itself, so the folder holds no half-run.

Units: none. Frame: none.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
import time
from collections.abc import Iterable
from pathlib import Path

__all__ = ["LOCK_NAME", "OUTPUT_NAMES", "OutputPathError", "check_output_file", "OutputFolder"]

LOCK_NAME = ".quadbug.lock"
#: The files a flight writes into its folder (cli.fly_to_folder, plots.FIGURE_NAMES).
OUTPUT_NAMES = ("video.mp4", "path.png", "xyz.png", "angles.png", "result.json")


class OutputPathError(ValueError):
    """An output path that cannot be used; the message names the option and the fix."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISDIR, "a folder"), (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def check_output_file(path: Path, option: str) -> None:
    """OutputPathError unless ``path`` is absent or a regular file (not a link)."""
    try:
        st = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # absent (its folder is checked when made)
        return
    except OSError as exc:
        raise OutputPathError(f"{option} {path}: cannot be checked ({exc.strerror}); "
                              f"choose another path with {option}") from exc
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISREG(st.st_mode):
        raise OutputPathError(
            f"{option} {path} is {_kind(st.st_mode)}; quadbug writes only regular files and does not "
            f"follow links: remove it or choose another path with {option}")


class OutputFolder:
    """A locked output folder for one run (module doc).

    Use: ``folder = OutputFolder(path, option="--out"); folder.lock()``; after the
    run ``folder.finish(written_names)``, or ``folder.abandon()`` when interrupted.
    """

    def __init__(self, path: Path, option: str = "--out") -> None:
        self.path = Path(path)
        self.option = option
        self._fd: int | None = None
        self._t0_ns = 0

    def check_files(self, names: Iterable[str] = OUTPUT_NAMES) -> None:
        """Refuse an output name in the folder that is not a regular file."""
        for name in names:
            check_output_file(self.path / name, f"{self.option} (its {name})")

    def lock(self) -> None:
        """Take the folder's lock; OutputPathError naming the other run if it is in use."""
        lock_path = self.path / LOCK_NAME
        check_output_file(lock_path, f"{self.option} (its {LOCK_NAME})")
        for _ in range(3):  # the file may be unlinked by a finishing run between open and lock
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise OutputPathError(
                        f"{self.option} {self.path} is in use by another quadbug run (pid {other}); "
                        f"wait for it to finish or choose another folder with {self.option}") from None
                raise
            try:
                same = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, str(os.getpid()).encode(), 0)
                self._fd = fd
                self._t0_ns = time.time_ns()
                return
            os.close(fd)
        raise OutputPathError(f"{self.option} {self.path}: could not take its lock; try again")

    def release(self) -> None:
        """Unlock without tidying the folder."""
        self._unlock()

    def _unlock(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path / LOCK_NAME)  # while holding it: the next run makes a new one
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def finish(self, written: Iterable[str]) -> tuple[list[str], list[str]]:
        """Remove the project's files that this run did not write again; unlock.

        Returns:
            (removed names, other names kept in the folder).
        """
        written = set(written)
        removed = []
        for name in OUTPUT_NAMES:
            p = self.path / name
            if name not in written and os.path.lexists(p):
                try:
                    p.unlink()
                    removed.append(name)
                except OSError:
                    pass
        kept = sorted(p.name for p in self.path.iterdir()
                      if p.name not in OUTPUT_NAMES and p.name != LOCK_NAME)
        self._unlock()
        return removed, kept

    def abandon(self) -> list[str]:
        """After an interrupt: remove temporaries and what this run wrote; unlock."""
        removed = []
        for p in list(self.path.iterdir()) if self.path.is_dir() else []:
            ours = p.name in OUTPUT_NAMES and p.is_file() and p.stat().st_mtime_ns >= self._t0_ns
            if ours or (p.name.startswith(".") and ".partial" in p.name):
                try:
                    p.unlink()
                    removed.append(p.name)
                except OSError:
                    pass
        self._unlock()
        return removed
