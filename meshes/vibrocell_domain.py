"""Write the 2D cell of a vibrocell case as a gmsh .msh file: the graded quadrilateral grid the scene builds
for it, with the physical groups base, left, right and top (and domain), to inspect or to edit in gmsh and
run with ``mesh.file``.

    python meshes/vibrocell_domain.py cases/vibrocell/walls_V3_gd.yaml [out.msh]   (default meshes/vibrocell_<case>.msh)
"""

import sys
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (the dolfinx wheel needs libmpi first)

from fem_granular.case import load_case
from fem_granular.scenes.vibrocell.problem import write_case_mesh

if __name__ == "__main__":
    case_path = Path(sys.argv[1])
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).with_name(f"vibrocell_{case_path.stem}.msh")
    case, _ = load_case(case_path)
    if case.dimension != 2:
        sys.exit(f"{case_path}: a 1D column (elastic walls); its mesh is cells_y intervals, no file to write")
    print(f"{out}: {write_case_mesh(case, out)} quadrilaterals")
