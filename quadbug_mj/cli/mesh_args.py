"""The command-line options of mesh obstacles, without importing MuJoCo.

``quadbug fly MAP --mesh FILE [--mesh-pos X Y Z] [--mesh-scale S] [--mesh-yaw DEG]``,
repeatable: each ``--mesh-pos/--mesh-scale/--mesh-yaw`` applies to the preceding
``--mesh`` (given before any ``--mesh``, or twice for one mesh, is a usage error).
:func:`add_mesh_arguments` adds them to a parser; the parsed ``namespace.meshes``
is a list of dicts (path, and pos_xyz / scale / yaw_deg when given) that
:func:`mesh_obstacles_from_args` turns into
:class:`~quadbug_mj.maps.meshes.MeshObstacle`. This module imports argparse only, so a
command line can be parsed before MuJoCo's OpenGL backend is chosen
(:mod:`quadbug_mj.cli`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

__all__ = ["add_mesh_arguments", "mesh_obstacles_from_args", "parse_mesh_args"]

_KEYS = {"mesh_pos": "pos_xyz", "mesh_scale": "scale", "mesh_yaw": "yaw_deg"}


class _MeshAction(argparse.Action):
    """--mesh FILE starts an obstacle; --mesh-pos/--mesh-scale/--mesh-yaw set the
    preceding one."""

    def __call__(self, parser, namespace, values, option_string=None):
        items = list(getattr(namespace, "meshes", None) or [])
        if self.dest == "meshes":
            items.append({"path": values})
        else:
            if not items:
                parser.error(f"{option_string} must follow a --mesh FILE (it sets that mesh)")
            key = _KEYS[self.dest]
            if key in items[-1]:
                parser.error(f"{option_string} given twice for --mesh {items[-1]['path']}")
            items[-1][key] = tuple(values) if isinstance(values, list) else values
        namespace.meshes = items


def add_mesh_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--mesh FILE [--mesh-pos X Y Z] [--mesh-scale S] [--mesh-yaw DEG]``
    (repeatable; each --mesh-pos/scale/yaw applies to the preceding --mesh) to a
    parser; read them back with :func:`mesh_obstacles_from_args`."""
    group = parser.add_argument_group("mesh obstacles (repeatable; --mesh-pos/-scale/-yaw set the "
                                      "preceding --mesh)")
    group.add_argument("--mesh", dest="meshes", metavar="FILE", action=_MeshAction, default=[],
                       help="add an obstacle mesh: binary STL, OBJ or MuJoCo MSH, in metres; "
                            "concave meshes are decomposed for collision (cached)")
    group.add_argument("--mesh-pos", dest="mesh_pos", metavar=("X", "Y", "Z"), nargs=3, type=float,
                       action=_MeshAction, help="where the mesh file's origin goes [m] (default 0 0 0)")
    group.add_argument("--mesh-scale", dest="mesh_scale", metavar="S", type=float, action=_MeshAction,
                       help="uniform scale of the mesh (0.001: a file in millimetres; default 1)")
    group.add_argument("--mesh-yaw", dest="mesh_yaw", metavar="DEG", type=float, action=_MeshAction,
                       help="rotation about z through the mesh's origin [deg] (default 0)")


def mesh_obstacles_from_args(namespace: argparse.Namespace) -> tuple:
    """The :class:`~quadbug_mj.maps.meshes.MeshObstacle` of a namespace parsed with
    :func:`add_mesh_arguments`.

    Raises:
        ValueError: a bad number (from :class:`~quadbug_mj.maps.meshes.MeshObstacle`).
    """
    from quadbug_mj.maps.meshes import MeshObstacle

    return tuple(MeshObstacle(**item) for item in (getattr(namespace, "meshes", None) or []))


def parse_mesh_args(argv: Sequence[str]) -> tuple:
    """MeshObstacles from command-line words alone (``["--mesh", "u.stl",
    "--mesh-pos", "5", "5", "0", ...]``); other words are an error."""
    parser = argparse.ArgumentParser(prog="quadbug fly MAP", add_help=False)  # exits 2 on errors
    add_mesh_arguments(parser)
    return mesh_obstacles_from_args(parser.parse_args(list(argv)))
