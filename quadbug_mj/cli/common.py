"""What every ``quadbug`` command shares: exit statuses, usage errors, output folders,
progress and Ctrl-C.

Imports the standard library only (and :mod:`quadbug_mj.outputs.files` inside the
functions that lock a folder), so a command line is parsed and its folders checked
before MuJoCo's OpenGL backend is chosen.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Sequence

__all__ = ["EXIT_REACHED", "EXIT_NOT_REACHED", "EXIT_USAGE", "EXIT_INCOMPLETE", "EXIT_INTERRUPTED",
           "DEFAULT_RENDERS", "UsageError", "Parser", "one_line", "usage", "package_version",
           "show_progress", "SigintFlag", "SIGINT_FLAGS", "interrupted", "ensure_writable_dir",
           "remove_created", "open_folder", "atomic_write_text", "json_safe", "check_json_path",
           "report_folder", "print_notices"]

EXIT_REACHED = 0
EXIT_NOT_REACHED = 1
EXIT_USAGE = 2
EXIT_INCOMPLETE = 3
EXIT_INTERRUPTED = 130
DEFAULT_RENDERS = Path("renders")


class UsageError(Exception):
    """A bad command line, an unusable map or output folder: exit 2, one line."""


class Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing the usage and exiting."""

    def error(self, message: str):  # noqa: D401 (argparse's name)
        raise UsageError(f"{message} (see '{self.prog} --help')")


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def usage(exc: BaseException) -> UsageError:
    """A library error as the one-line UsageError a command reports (exit 2)."""
    return UsageError(one_line(exc))


def package_version() -> str:
    try:
        from importlib.metadata import version
        return version("quadbug_mj")
    except Exception:  # not installed: the package's own attribute
        from quadbug_mj._version import __version__
        return __version__


# -- progress and Ctrl-C ------------------------------------------------------------
def show_progress(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


class SigintFlag:
    """Records that SIGINT arrived (then raises KeyboardInterrupt as Python does), so a
    failure that Ctrl-C causes in a child process (ffmpeg) is told from a real one."""

    def __init__(self) -> None:
        self.seen = False

    def __call__(self, signum, frame) -> None:
        self.seen = True
        raise KeyboardInterrupt



SIGINT_FLAGS: list[SigintFlag] = []  # the handler installed by main(), if any (a stack, never global state)

def interrupted() -> bool:
    return bool(SIGINT_FLAGS) and SIGINT_FLAGS[-1].seen



# -- output folders ---------------------------------------------------------------
def ensure_writable_dir(path: Path, option: str = "--out") -> list[Path]:
    """Create ``path`` (and parents) and test-write a file in it; UsageError naming
    the folder and ``option`` if that fails (folders created by the attempt are
    removed). Returns the folders it created, deepest first."""
    path = Path(path)
    created = []
    p = path
    while not p.exists() and p != p.parent:
        created.append(p)
        p = p.parent
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".quadbug-write-test-", dir=path)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        for d in created:  # deepest first
            try:
                d.rmdir()
            except OSError:
                pass
        reason = exc.strerror or type(exc).__name__
        raise UsageError(f"{option}: output folder {path} is not writable ({reason}); "
                         f"choose another with {option}") from exc
    return created



def remove_created(created: Sequence[Path]) -> None:
    for d in created:  # deepest first; only if still empty
        try:
            d.rmdir()
        except OSError:
            pass



def open_folder(path: Path, option: str = "--out"):
    """Create, check and lock an output folder (:class:`quadbug_mj.outputs.files.OutputFolder`);
    UsageError naming ``option`` (and nothing left behind) if it cannot be used."""
    from quadbug_mj.outputs.files import OutputFolder, OutputPathError

    created = ensure_writable_dir(path, option)
    folder = OutputFolder(path, option)
    try:
        folder.check_files()
        folder.lock()
    except (OutputPathError, OSError) as exc:
        remove_created(created)
        raise UsageError(one_line(exc)) from exc
    folder.created = created
    return folder



def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text)
    os.replace(tmp, path)



def json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    return v



def check_json_path(json_path: Path) -> None:
    from quadbug_mj.outputs.files import OutputPathError, check_output_file

    if json_path.is_dir() and not json_path.is_symlink():
        raise UsageError(f"--json {json_path} is a folder; give a file name with --json")
    try:
        check_output_file(json_path, "--json")
    except OutputPathError as exc:
        raise UsageError(one_line(exc)) from exc



def report_folder(folder, written: Sequence[str]) -> None:
    removed, kept = folder.finish(written)
    if removed:
        print(f"  removed from {folder.path}{os.sep} (an earlier run's, not written by this one): "
              + ", ".join(removed))
    if kept:
        print(f"  kept other files in {folder.path}{os.sep}: " + ", ".join(kept[:8])
              + (f" (+{len(kept) - 8} more)" if len(kept) > 8 else ""))



def print_notices(mission, command: str, args=None) -> None:
    """The map's physics replaced by the project's; a tilt limit the PFC does not enforce."""
    for line in mission.world.physics_notices:
        print(f"quadbug {command}: notice: {one_line(line)}", file=sys.stderr)
    if args is not None and getattr(args, "max_tilt_deg", None) is not None and mission.settings.controller == "pfc":
        print(f"quadbug {command}: notice: --controller pfc does not enforce --max-tilt "
              f"{args.max_tilt_deg:g}: the paper's PFC has no constraints (its tilt is what the flight "
              "gives); the limit only caps the speed (the governor)", file=sys.stderr)



