"""Make ``assets/yumi/assets/*.stl`` from the Orebro description's coarse STL meshes.

The video renderer's time grows with the triangle count (software GL draws every mesh three
times a frame with shadows), so the meshes that are many triangles for their size on screen are
decimated by quadric edge collapse (MeshLab's, through pymeshlab, with its quality, normal,
topology and boundary safeguards and optimal vertex placement): links 1-6 to 20 % of their
triangles, the gripper base and finger to 40 %. The body (large in the robot camera's view) and
link 7 (450 triangles) are copied unchanged. Rendered at 640x480 from both cameras, these meshes
are closer to the full-count source than the earlier 40 % fast-simplification meshes with half
their triangles (the numbers are in assets/yumi/README.md, item 11).
``tests/assets/test_yumi_meshes.py`` checks each result's bounding box against the source's
(1 mm).

A development tool, not part of the package (it needs ``pip install pymeshlab==2025.7.post1``,
which the project does not depend on; MeshLab is GPL, its output meshes stay under the source's
BSD licence). From the repository root:

    python assets/yumi/tools/decimate_meshes.py ../shared/reference/yumi/meshes_coarse
"""

from __future__ import annotations

import hashlib
import shutil
import struct
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "assets"

# Output name -> (source path under meshes_coarse/, fraction of triangles kept).
MESHES: dict[str, tuple[str, float]] = {
    "body.stl": ("body.stl", 1.0),
    **{f"link_{k}.stl": (f"link_{k}.stl", 0.2) for k in range(1, 7)},
    "link_7.stl": ("link_7.stl", 1.0),
    "gripper_base.stl": ("gripper/base.stl", 0.4),
    "gripper_finger.stl": ("gripper/finger.stl", 0.4),
}

_TRIANGLE = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def read_stl(path: Path) -> np.ndarray:
    """Triangle corners (n, 3, 3) of a binary STL."""
    raw = path.read_bytes()
    (count,) = struct.unpack_from("<I", raw, 80)
    if len(raw) != 84 + 50 * count:
        raise SystemExit(f"{path}: not a binary STL of {count} triangles")
    return np.frombuffer(raw, dtype=_TRIANGLE, count=count, offset=84)["v"].astype(np.float64)


def decimate(corners: np.ndarray, keep: float) -> np.ndarray:
    """The same surface with ``keep`` of its triangles (quadric edge collapse, MeshLab)."""
    import pymeshlab

    verts, index = np.unique(corners.reshape(-1, 3), axis=0, return_inverse=True)
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(verts, index.reshape(-1, 3)))
    # the safeguards keep the silhouette and the shading: no flipped normals, no holes, no
    # moved open edges; planar quadrics keep flat faces flat (fast-simplification, used before,
    # stopped at ~40 % on links 1-4, whose non-manifold edges it cannot collapse)
    meshes.meshing_decimation_quadric_edge_collapse(
        targetfacenum=round(keep * len(corners)), qualitythr=0.5, preserveboundary=True,
        preservenormal=True, preservetopology=True, optimalplacement=True, planarquadric=True,
        autoclean=True)
    out = meshes.current_mesh()
    return np.asarray(out.vertex_matrix(), dtype=np.float64)[np.asarray(out.face_matrix())]


def write_stl(path: Path, corners: np.ndarray, header: bytes) -> None:
    """A binary STL with face normals from the corners' winding, written via a temp file."""
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(len(corners), dtype=_TRIANGLE)
    rec["normal"], rec["v"] = normal, corners
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(header.ljust(80)[:80] + struct.pack("<I", len(rec)) + rec.tobytes())
    tmp.replace(path)


def main(src: Path) -> None:
    for name, (rel, keep) in MESHES.items():
        source, target = src / rel, OUT / name
        if keep >= 1.0:
            shutil.copyfile(source, target)
        else:
            write_stl(target, decimate(read_stl(source), keep),
                      f"hrc_sim: {rel} decimated to {keep:.0%}".encode())
        digest = hashlib.sha256(target.read_bytes()).hexdigest()[:16]
        print(f"{name}: {len(read_stl(source))} -> {len(read_stl(target))} triangles, "
              f"sha256 {digest}")
    shutil.copyfile(src / "LICENSE.license.dat.txt", OUT / "LICENSE")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__.strip().splitlines()[-1].strip())
    main(Path(sys.argv[1]))
