"""What a flight leaves behind: result files, figures, tables and the video.

Owns output folders and the result files (:mod:`.files`: ``result.json`` +
``series.npz``, written atomically, locked folders, and their reader), the paper's
figures (:mod:`.plots`), its tables (:mod:`.tables`), the video (:mod:`.render`:
scene, overlays, encoding, worker processes) and MuJoCo's OpenGL backend
(:mod:`.gl_backend`, chosen before MuJoCo is imported).

May import every layer below (the flight's result is :mod:`quadbug_mj.mission`'s).

Interface (loaded on first use): :func:`load_result`, :func:`flight_result`,
:class:`OutputFolder`, :func:`render_video`, :class:`VideoSettings`,
:func:`flight_figures`, :func:`write_tables`.
"""

from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("load_result", "flight_result", "OutputFolder", "summary_dict", "write_series"), "files"),
    "render_video": "quadbug_mj.outputs.render", "VideoSettings": "quadbug_mj.outputs.render",
    "flight_figures": "plots", "comparison_figure": "plots", "write_tables": "tables",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
