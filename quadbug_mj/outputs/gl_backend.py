"""Choosing MuJoCo's OpenGL backend, and the error when there is none.

MuJoCo's Python package picks its OpenGL backend from the ``MUJOCO_GL``
environment variable **once, when** ``mujoco`` **is first imported**
(``mujoco/rendering/classic/gl_context.py``). So the choice must be made before
any module of this package that imports mujoco is imported; the CLI and the
tests call :func:`configure_gl_backend` first. This module does not import mujoco.

The rules:

* ``MUJOCO_GL`` already set: left alone (the user chose).
* no ``DISPLAY`` (headless: CI, ssh, containers): ``egl``. EGL works through
  Mesa's software renderer (llvmpipe) on a machine without a GPU (field notes).
* a ``DISPLAY``: left unset, so MuJoCo uses GLFW.
* ``rendering=False`` (``--no-video``): ``disable``, so a machine without any
  OpenGL library can still fly and plot (``import mujoco`` itself fails there when
  it is asked for a backend it cannot load).

When the backend cannot be loaded, :func:`import_mujoco` and the renderer raise
:class:`~quadbug_mj.errors.RenderError` with :func:`gl_install_hint`.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
from collections.abc import MutableMapping
from types import ModuleType

from quadbug_mj.errors import RenderError

__all__ = ["configure_gl_backend", "import_mujoco", "gl_install_hint", "gl_failure"]

_DISABLED = ("disable", "disabled", "off", "false", "0")


def configure_gl_backend(*, rendering: bool = True,
                         environ: MutableMapping[str, str] | None = None) -> str | None:
    """Set ``MUJOCO_GL`` for this process before mujoco is imported (module doc).

    Args:
        rendering: False when nothing will be rendered: sets ``disable``.
        environ: the environment to edit (default ``os.environ``).

    Returns:
        The value of ``MUJOCO_GL`` after the call (None: unset, MuJoCo's GLFW).
        If mujoco was already imported the call changes nothing: MuJoCo's choice
        is made; the current value is returned.
    """
    env = os.environ if environ is None else environ
    if environ is None and "mujoco" in sys.modules:
        return env.get("MUJOCO_GL")
    if not rendering:
        env["MUJOCO_GL"] = "disable"
    elif not env.get("MUJOCO_GL") and not env.get("DISPLAY"):
        env["MUJOCO_GL"] = "egl"
    return env.get("MUJOCO_GL")


def gl_install_hint() -> str:
    """What to install or set when MuJoCo cannot render off-screen."""
    return ("Install an OpenGL backend for MuJoCo's off-screen renderer: headless EGL "
            "(Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri; Mesa's software "
            "renderer needs no GPU) with MUJOCO_GL=egl, or OSMesa (apt-get install libosmesa6) "
            "with MUJOCO_GL=osmesa, or GLFW with a display (libgl1 libglfw3) with "
            "MUJOCO_GL=glfw. Flights, figures and tables still work without video: "
            "add --no-video.")


def gl_failure(cause: BaseException | str) -> RenderError:
    """A :class:`RenderError` naming the backend, the cause and the fix."""
    backend = os.environ.get("MUJOCO_GL") or "unset (GLFW)"
    text = f"{type(cause).__name__}: {cause}" if isinstance(cause, BaseException) else str(cause)
    text = " ".join(text.split())
    if len(text) > 300:
        text = text[:297] + "..."
    return RenderError(f"MuJoCo cannot render (MUJOCO_GL={backend}): {text}. {gl_install_hint()}")


def import_mujoco() -> ModuleType:
    """``import mujoco``, turning a failure to load the OpenGL backend into a
    :class:`RenderError` (MuJoCo raises AttributeError / ImportError / OSError from
    deep inside PyOpenGL when, e.g., ``MUJOCO_GL=osmesa`` and libOSMesa is missing)."""
    if "mujoco" in sys.modules:
        return sys.modules["mujoco"]
    try:
        return importlib.import_module("mujoco")
    except ModuleNotFoundError as exc:
        if (exc.name or "").startswith("mujoco"):
            raise
        raise gl_failure(exc) from exc
    except RuntimeError as exc:  # an invalid MUJOCO_GL value
        raise gl_failure(exc) from exc
    except (ImportError, AttributeError, OSError) as exc:
        if os.environ.get("MUJOCO_GL", "").lower() in _DISABLED:
            raise
        raise gl_failure(exc) from exc


@contextlib.contextmanager
def probe_context():
    """A current 16 x 16 off-screen OpenGL context of MuJoCo's backend, freed
    afterwards: for checks before a flight. Any failure inside (no backend, no
    context, a GL call that fails) becomes :func:`gl_failure`'s RenderError."""
    import mujoco

    gl = None
    try:
        # MuJoCo's backends set ``_context`` inside __init__; when the library is
        # missing the constructor raises first and the half-built object's __del__
        # (free) then fails on the missing attribute, printing a traceback at exit.
        # A class-level None makes free() of such an object a no-op.
        context_class = mujoco.GLContext
        if "_context" not in vars(context_class):
            context_class._context = None
        gl = context_class(16, 16)
        gl.make_current()
        yield gl
    except Exception as exc:  # AttributeError (MUJOCO_GL=disable), ImportError, FatalError, ...
        raise gl_failure(exc) from exc
    finally:
        if gl is not None:
            try:
                gl.free()
            except Exception:
                pass
