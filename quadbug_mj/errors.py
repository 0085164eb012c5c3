"""The project's exceptions.

Each derives from a built-in exception so that callers who do not know the project
can still catch it (``except ValueError``). Messages name the bad value, the file
and the fix. Other modules add their exceptions here.

Layer 0: every layer may import it; it imports nothing of the package.
"""

from __future__ import annotations

__all__ = ["MapError", "MeshError", "PlannerError", "RenderError"]


class MapError(ValueError):
    """A map file cannot be used: missing, not MJCF, does not compile, not static,
    bad custom numerics, or a start/goal inside or too near an obstacle.

    The message names the file and says what to change.
    """


class MeshError(ValueError):
    """A mesh file cannot be used as an obstacle: missing or unreadable, a format
    MuJoCo does not read (ASCII STL, .ply, ...), empty or degenerate, non-finite,
    implausibly large or small (units), too many faces, or a map's mesh path that
    leaves the map's folder (:mod:`quadbug_mj.maps.meshes`).

    The message names the file and says what to change.
    """


class RenderError(RuntimeError):
    """Video cannot be rendered or encoded: no usable OpenGL backend for MuJoCo's
    off-screen renderer, or the encoder failed.

    The message says what to install or set (``MUJOCO_GL``), and that flights
    still run without video (``quadbug fly ... --no-video``).
    """


class PlannerError(ValueError):
    """A planner cannot be used or failed: an unknown name, a plug-in
    (``package.module:Class``) that cannot be imported or built, bad parameters, or a
    plug-in whose step raised or returned something the protocol does not allow
    (:mod:`quadbug_mj.planning.protocol`).

    The message names the planner, the period (mid-flight) and what to change.
    """
