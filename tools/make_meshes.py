"""Write the meshes of the example problems into ``problems/meshes/``.

    python tools/make_meshes.py

cuboid.stl (0.2 × 0.2 × 0.22 m box), ellipsoid.ply (semi-axes 0.11, 0.11,
0.03 m, a subdivided icosahedron) and mug.ply (cageopt.mesh_objects.load.MugShape's
defaults: a solid body of radius 0.05 m and height 0.16 m with a torus handle).
The files are committed; this script documents how they were made.
"""

from __future__ import annotations

from pathlib import Path

from cageopt.mesh_objects import load as meshes

OUT = Path(__file__).resolve().parents[1] / "problems" / "meshes"


def main() -> None:
    OUT.mkdir(exist_ok=True)
    shapes = {
        "cuboid.stl": meshes.cuboid([0.2, 0.2, 0.22]),
        "ellipsoid.ply": meshes.ellipsoid([0.11, 0.11, 0.03], subdivisions=3),
        "mug.ply": meshes.mug(meshes.MugShape(), sections=48),
    }
    for name, mesh in shapes.items():
        meshes.validate_mesh(mesh, name)
        mesh.export(OUT / name)
        print(f"{OUT / name}: {len(mesh.faces)} triangles, volume {mesh.volume:.6f} m^3")


if __name__ == "__main__":
    main()
