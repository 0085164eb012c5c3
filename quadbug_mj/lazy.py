"""Re-exports that load on first use (PEP 562), for package interfaces.

Some packages' public names live in modules that import MuJoCo, matplotlib or numba;
MuJoCo must not be imported before the command line has chosen its OpenGL backend
(it reads ``MUJOCO_GL`` once, at import). A package lists its names and the submodule
of each; :func:`lazy_exports` gives it the module ``__getattr__`` and ``__dir__`` that
import a submodule when one of its names is first used. Layer 0: imports nothing of
the package.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[Callable, Callable]:
    """(``__getattr__``, ``__dir__``) for ``package`` whose public name ``n`` is
    ``exports[n]``'s attribute of the same name; ``exports[n]`` is a submodule, relative
    (``"scene"``) or absolute (``"quadbug_mj.mission.assembly"``). A name is imported
    once and then kept in the package's namespace."""
    def __getattr__(name: str):
        where = exports.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = importlib.import_module(where if "." in where else f"{package}.{where}")
        value = getattr(module, name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
