"""User obstacle meshes: validated, placed, and made to collide where the rays see them.

A mesh obstacle is a triangle-mesh file (binary STL, Wavefront OBJ or MuJoCo's
legacy binary MSH: the formats MuJoCo 4.0.1 decodes, ``stl_decoder``,
``obj_decoder`` and the MSH reader) placed in a map, either from the command line
(:class:`MeshObstacle`, :func:`mesh_edit_spec`) or inside the map's own MJCF
(``<asset><mesh file=.../></asset>`` and ``<geom type="mesh" .../>``,
:func:`treat_map_meshes`, called by :func:`quadbug_mj.sim.world.build_world`).

Concave meshes, truthfully. MuJoCo collides with a mesh's *convex hull*, while
its rangefinders (``mj_ray``) hit the *real triangles* (field notes). A U-shaped
building would then "collide" in its open courtyard while every sensor reports
free space there. So a concave mesh becomes two kinds of geom:

* the original mesh: ``contype = conaffinity = 0`` (it never collides), visible,
  and hit by the rays (``mj_ray`` does not look at contype/conaffinity; measured
  and tested: a rangefinder reads a contype-0 box exactly);
* its convex parts (CoACD, Wei et al., SIGGRAPH 2022): collision-only geoms with
  ``rgba`` alpha 0 and no material (MuJoCo's ray and its scene ignore geoms whose
  alpha is 0, but a *material's* alpha overrides the geom's for rays, measured:
  so the parts carry no material), ``contype``/``conaffinity`` those of the
  original (1/1 for user meshes), in geom group 3.

A mesh whose volume is within ``convex_tolerance`` (1 %) of its hull's is
convex: it keeps one geom that collides and is seen, no decomposition.

Fidelity of the decomposition (:func:`decomposition_fidelity`; the worked
example ``models/meshes/u_building.stl``, a 6 x 5 x 10 m U with a 2.4 x 3.8 m
courtyard, CoACD 1.0.x threshold 0.05, measured on the project's machine with
``benchmarks/bench_meshes.py``): 3 parts; sum of the parts' volumes / mesh
volume 1.0006; Monte-Carlo union volume / mesh volume 1.001, IoU 0.9994 (20000
samples); the parts' surfaces reach at most 3.9 mm outside the mesh (CoACD's
cut planes land a few mm off the inner corners) and the mesh surface lies at
most 0.2 mm outside the parts. Thresholds 0.02 and 0.2 give the same 3 parts
for this shape. Cold decomposition 1.2-2.7 s, cached 5-7 ms. Curved concave
shapes are cut less exactly: the union of the parts' hulls over-approximates
the shape by up to about ``threshold`` times the mesh's size (CoACD's
concavity metric is a Hausdorff-type distance on the normalised mesh).
Tune ``DecompositionSettings.threshold`` (coacd's
``threshold``, 0.01..1): smaller is more faithful, more parts, slower (the time
grows about linearly with the number of parts); check with
:func:`decomposition_fidelity`, and see ``benchmarks/bench_meshes.py``.

The cache: the parts of a file are stored in
``<mesh>.coacd-cache/<sha256>.npz`` next to the mesh, the key being the SHA-256
of the file's bytes and of the CoACD parameters and version, so a second run
does not decompose again and an edited file is decomposed again. If the mesh's
folder is not writable the cache is ``$XDG_CACHE_HOME/quadbug_mj/coacd``
(``~/.cache/quadbug_mj/coacd``).

Placement (:class:`MeshObstacle`): ``pos_xyz`` is where the mesh file's own
origin goes in the world, ``yaw_deg`` rotates the mesh about the world z axis
through that origin, ``scale`` scales it uniformly about it. MuJoCo re-centres
mesh vertices at compile time (field notes) and moves the geom frame by the
same offset (measured: ``geom_pos = pos + mesh_pos``), so the vertices land at
``pos + Rz(yaw) (scale v)``, which a test checks against the compiled model.

Footprints (:func:`footprint`, :func:`triangle_footprint`): the true xy shape
of the mesh within the altitude band (cross-sections at five heights in the band,
plus the projection of the non-vertical triangles in it), not the convex hull,
so a start inside the U's courtyard is allowed and a start inside its walls is
refused before flying.

Where each part lives: :mod:`.validation` (reading and checking files,
:class:`MeshObstacle`), :mod:`.decomposition` (CoACD's parts, their cache and
fidelity), :mod:`.placement` (footprints, and meshes in the MjSpec).

Units: metres, degrees only in ``yaw_deg``. Frame: world, z up.
"""

from quadbug_mj.errors import MeshError
from quadbug_mj.maps.meshes.decomposition import (DecompositionSettings, cache_paths, decompose,
                                                  decomposition_fidelity)
from quadbug_mj.maps.meshes.placement import (OBSTACLE_RGBA, PART_GROUP, add_mesh_footprints, footprint,
                                              footprint_polygons, map_mesh_roots, mesh_edit_spec, mesh_is_convex,
                                              treat_map_meshes, triangle_footprint, validate_map_meshes)
from quadbug_mj.maps.meshes.validation import (MAX_EXTENT_M, MAX_FACES, MESH_FORMATS, MIN_EXTENT_M, MeshInfo,
                                               MeshObstacle, prism_mesh, read_mesh, validate_mesh,
                                               write_binary_stl)

__all__ = [
    "MESH_FORMATS", "MAX_FACES", "MAX_EXTENT_M", "MIN_EXTENT_M", "OBSTACLE_RGBA", "PART_GROUP",
    "MeshInfo", "MeshObstacle", "DecompositionSettings", "MeshError",
    "read_mesh", "validate_mesh", "decompose", "decomposition_fidelity",
    "mesh_edit_spec", "mesh_is_convex", "footprint", "triangle_footprint", "treat_map_meshes",
    "validate_map_meshes", "map_mesh_roots", "add_mesh_footprints", "footprint_polygons",
    "write_binary_stl", "cache_paths", "prism_mesh",
]
