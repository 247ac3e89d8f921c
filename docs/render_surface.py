"""Render a reconstructed fluid surface (a splashsurf mesh of a sleepy-sph frame) to a PNG.

    pip install pyvista        # pulls vtk, numpy, matplotlib, pillow
    python3 docs/render_surface.py MESH.vtk OUT.png [--run RUN_DIR --time T]
        [--tank X0 Y0 Z0 X1 Y1 Z1] [--size W H]

Renders off screen (pyvista / VTK; without a display VTK falls back to EGL or OSMesa, or run
it under `xvfb-run`). The mesh is drawn as a shaded water surface, the tank as its edges; with
`--run`, the run folder's rigid bodies (`body_NAME.vtk`, in the body frame) are drawn at their
poses in `bodies.csv` at the row whose time is closest to `T`. Coordinates are the scene's
(y up); the camera looks at the tank obliquely from the front (+z) and above.
"""

import argparse
import csv
import os

import numpy as np
import pyvista as pv


def quat_matrix(qx, qy, qz, qw):
    """Rotation matrix of the unit quaternion (qx, qy, qz, qw)."""
    return np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )


def bodies_at(run_dir, time):
    """(name, mesh in world coordinates) of every body in RUN_DIR at the pose nearest `time`."""
    rows = list(csv.DictReader(open(os.path.join(run_dir, "bodies.csv"))))
    if not rows:
        return []
    t_near = min({float(r["time"]) for r in rows}, key=lambda t: abs(t - time))
    out = []
    for r in rows:
        if float(r["time"]) != t_near:
            continue
        path = os.path.join(run_dir, "body_%s.vtk" % r["body"])
        if not os.path.exists(path):
            continue
        mesh = pv.read(path)
        rot = quat_matrix(*(float(r[k]) for k in ("qx", "qy", "qz", "qw")))
        pos = np.array([float(r[k]) for k in ("x", "y", "z")])
        mesh.points = mesh.points @ rot.T + pos
        out.append((r["body"], mesh))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--run", help="run folder with bodies.csv and body_*.vtk")
    ap.add_argument("--time", type=float, default=0.0, help="time of the frame, s (for --run)")
    ap.add_argument("--tank", type=float, nargs=6, default=[0.0, 0.0, 0.0, 1.6, 0.8, 0.4],
                    metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                    help="tank box (default: the default scene's)")
    ap.add_argument("--size", type=int, nargs=2, default=[1000, 640], metavar=("W", "H"))
    args = ap.parse_args()

    mesh = pv.read(args.mesh)
    # splashsurf writes an UNSTRUCTURED_GRID of triangles: the same cell list makes a PolyData
    surface = mesh if isinstance(mesh, pv.PolyData) else pv.PolyData(mesh.points, mesh.cells)
    surface = surface.compute_normals(auto_orient_normals=False, split_vertices=False)
    p = pv.Plotter(off_screen=True, window_size=args.size)
    p.set_background("white")
    p.add_mesh(surface, color="#5aa5dc", smooth_shading=True, specular=0.5, specular_power=30)
    x0, y0, z0, x1, y1, z1 = args.tank
    p.add_mesh(pv.Box(bounds=(x0, x1, y0, y1, z0, z1)).extract_all_edges(), color="#606060",
               line_width=2)
    # the floor, so that the water's footprint reads
    p.add_mesh(pv.Box(bounds=(x0, x1, y0 - 0.01 * (y1 - y0), y0 - 1e-3, z0, z1)),
               color="#d8d8d8")
    if args.run:
        for _, body in bodies_at(args.run, args.time):
            p.add_mesh(body, color="#e0a030", smooth_shading=False)
    centre = np.array([(x0 + x1) / 2, (y0 + y1) * 0.45, (z0 + z1) / 2])
    extent = max(x1 - x0, y1 - y0, z1 - z0)
    p.camera.focal_point = centre
    p.camera.position = centre + extent * np.array([0.45, 0.8, 1.45])
    p.camera.up = (0, 1, 0)
    p.camera.view_angle = 30
    p.reset_camera_clipping_range()
    p.screenshot(args.out)


if __name__ == "__main__":
    main()
