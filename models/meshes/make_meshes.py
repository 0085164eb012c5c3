"""Generate the project's example obstacle meshes (CC0, see README.md).

    python models/meshes/make_meshes.py

u_building.stl: a U-shaped building, binary STL, metres, z up. Its origin is the
middle of the outer face of its base, on the ground: x -3..3 m, y 0..5 m,
z 0..10 m; the base is y 0..1.2 m, the arms 1.8 m thick, the courtyard
x -1.2..1.2 m, y 1.2..5 m, open towards +y. Concave: its convex hull (a 6 x 5 m
block) would fill the courtyard that the rangefinders see as free.
"""

from pathlib import Path

from shapely.geometry import Polygon

from quadbug_mj.maps.meshes import prism_mesh, write_binary_stl

HERE = Path(__file__).resolve().parent

#: The U's outline (x, y) [m], counter-clockwise.
U_OUTLINE = [(-3.0, 0.0), (3.0, 0.0), (3.0, 5.0), (1.2, 5.0), (1.2, 1.2),
             (-1.2, 1.2), (-1.2, 5.0), (-3.0, 5.0)]
HEIGHT_M = 10.0


def main() -> None:
    verts, faces = prism_mesh(Polygon(U_OUTLINE), 0.0, HEIGHT_M)
    write_binary_stl(HERE / "u_building.stl", verts, faces)
    print(f"u_building.stl: {len(verts)} vertices, {len(faces)} faces")


if __name__ == "__main__":
    main()
