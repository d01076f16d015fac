"""Write the collapse domain of a case as a gmsh .msh file: the mesh the scene builds for it, with the
physical groups axis, bed, wall and top (and domain), to inspect or to edit in gmsh and run with
``mesh.file``.

    python meshes/collapse_domain.py cases/collapse/a1.yaml [out.msh]     (default meshes/collapse_a1.msh)

Written binary (.msh 4.1): read back it gives the very mesh the scene builds in memory (tests/test_mesh_files.py).
"""

import sys
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (the dolfinx wheel needs libmpi first)

from fem_granular.case import load_case
from fem_granular.scenes.collapse.mesh import write_case_mesh

if __name__ == "__main__":
    case_path = Path(sys.argv[1])
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).with_name(f"collapse_{case_path.stem}.msh")
    case, _ = load_case(case_path)
    print(f"{out}: {write_case_mesh(case, out)} triangles")
