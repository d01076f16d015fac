"""The problem-size guard: estimates of cells and dofs against the real meshes and spaces, the refusal
of oversized cases (one CaseError line naming the keys), the bundled cases accepted, the mesh progress line."""

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import logging
import time

import pytest

from conftest import CASES
from fem_granular.case import CaseError, load_case
from fem_granular.case.size import DEFAULT_MAX_DOFS, MAX_CELLS, check_size, estimate_size, lu_bytes

GB = 1e9


def _case(name, *overrides):
    return load_case(CASES / name, list(overrides))[0]


class _Capture(logging.Handler):
    """Records of the package's loggers, whatever setup_logging did to propagation."""

    def __init__(self):
        super().__init__(logging.DEBUG)
        self.records = []

    def emit(self, record):
        self.records.append(record)


@pytest.fixture
def captured():
    handler, logger = _Capture(), logging.getLogger("fem_granular")
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    yield handler.records
    logger.removeHandler(handler)
    logger.setLevel(level)


def _within(estimate, real, factor):
    return real / factor <= estimate <= real * factor


# ---- estimates against the real problems -------------------------------------------------------

@pytest.mark.parametrize("name, overrides", [
    ("incline/single_first_order.yaml", ("mesh.cells=50",)),
    ("incline/fig2_zero_order.yaml", ("mesh.cells=30", "mesh.degree=3")),
])
def test_incline_estimate_is_the_problems_dofs(name, overrides):
    from fem_granular.scenes.incline.problem import InclineProblem, interval_mesh

    case = _case(name, *overrides)
    size = estimate_size(case)
    problem = InclineProblem(interval_mesh(case.mesh.cells), case.physics.model, case.physics.parameters(),
                             case.mesh.degree)
    assert size["cells"] == case.mesh.cells
    assert size["dofs"] == problem.dofs


@pytest.mark.parametrize("name, overrides", [
    ("vibrocell/column_V3_gd.yaml", ()),                                    # 1D column
    ("vibrocell/walls_V3_gd.yaml", ("mesh.cells_x=4", "mesh.cells_y=12", "mesh.velocity_degree=3")),  # 2D, Q3
])
def test_vibrocell_estimate_is_the_problems_dofs(name, overrides):
    from fem_granular.scenes.vibrocell.problem import VibrocellProblem

    case = _case(name, *overrides)
    size = estimate_size(case)
    problem = VibrocellProblem(case)
    tdim = problem.mesh.topology.dim
    assert size["cells"] == problem.mesh.topology.index_map(tdim).size_global
    assert size["dofs"] == problem.dofs


@pytest.mark.parametrize("name, overrides", [
    ("collapse/a1.yaml", ()),                                        # axisymmetric, uniform fine column
    ("collapse/a5.yaml", ("mesh.width=6", "mesh.h_over_d=1.5")),      # graded: column and far factors
])
def test_collapse_estimate_within_a_factor_of_the_gmsh_mesh(name, overrides):
    """Estimated triangles and Taylor-Hood dofs within 1.5x of the real ones (measured: within 3 %)."""
    import basix.ufl
    from dolfinx import fem

    from fem_granular.scalars import global_dofs
    from fem_granular.scenes.collapse.mesh import collapse_mesh
    from fem_granular.scenes.collapse.size import mesh_sizes

    case = _case(name, *overrides)
    size = estimate_size(case)
    msh, _ = collapse_mesh(**mesh_sizes(case))
    cells = msh.topology.index_map(2).size_global
    P2 = basix.ufl.element("Lagrange", msh.basix_cell(), 2, shape=(2,))
    P1 = basix.ufl.element("Lagrange", msh.basix_cell(), 1)
    W = fem.functionspace(msh, basix.ufl.mixed_element([P2, P1]))  # CollapseProblem.W
    dofs = global_dofs(W)
    assert _within(size["cells"], cells, 1.5), (size["cells"], cells)
    assert _within(size["dofs"], dofs, 1.5), (size["dofs"], dofs)
    assert _within(size["dofs"], dofs, 1.1), "the fit was within 3 %: something in the mesh changed"


# ---- refusals and acceptances -------------------------------------------------------------------

@pytest.mark.parametrize("name, overrides, keys", [
    ("collapse/a1.yaml", ("mesh.width=1e4",), ("mesh.width = 10000",)),
    ("vibrocell/walls_V3_gd.yaml", ("mesh.cells_x=2000", "mesh.cells_y=100000"),
     ("mesh.cells_x = 2000", "mesh.cells_y = 100000")),
])
def test_hostile_sizes_are_refused_in_one_line_naming_the_keys(name, overrides, keys):
    case = _case(name, *overrides)
    t0 = time.perf_counter()
    with pytest.raises(CaseError) as error:
        check_size(case)
    assert time.perf_counter() - t0 < 2.0  # arithmetic, no mesh
    message = str(error.value)
    assert "\n" not in message
    for key in keys:
        assert key in message
    assert "dofs" in message and "--max-dofs N" in message and f"{DEFAULT_MAX_DOFS:,}" in message


def test_memory_limit_holds_whatever_max_dofs_says():
    case = _case("collapse/a1.yaml", "mesh.width=1e4")  # ~4e7 dofs, ~200 GB
    with pytest.raises(CaseError, match="memory"):
        check_size(case, max_dofs=10 ** 9, memory=64 * GB)
    with pytest.raises(CaseError, match="absolute bound"):
        check_size(_case("collapse/a1.yaml", "mesh.width=1e300"), max_dofs=10 ** 40, memory=1e40)
    assert MAX_CELLS < 10 ** 12


def test_max_dofs_is_the_limit_and_can_be_raised():
    case = _case("incline/single_first_order.yaml", "mesh.cells=200000", "mesh.degree=4")  # 3.2e6 dofs
    assert check_size(case, memory=64 * GB)["dofs"] == 3_200_004  # under the default 5e6
    with pytest.raises(CaseError, match=r"mesh.cells = 200000.*mesh.degree = 4.*3,200,004 dofs"):
        check_size(case, max_dofs=3_000_000, memory=64 * GB)
    size = check_size(case, max_dofs=4_000_000, memory=64 * GB)
    assert size["dofs"] == 3_200_004
    with pytest.raises(CaseError, match="limit of 1,000 dofs"):
        check_size(_case("collapse/a1.yaml"), max_dofs=1000)


def test_memory_estimate_grows_with_ranks_and_dofs():
    assert lu_bytes(10 ** 6, "vibrocell", ranks=2) > lu_bytes(10 ** 6, "vibrocell")
    assert lu_bytes(10 ** 6, "collapse") > 2 * lu_bytes(4 * 10 ** 5, "collapse") - 2 * lu_bytes(0, "collapse")


@pytest.mark.parametrize("path", sorted(CASES.rglob("*.yaml")), ids=lambda p: str(p.relative_to(CASES)))
def test_every_bundled_case_is_accepted(path):
    case, _ = load_case(path)
    size = check_size(case)
    assert 0 < size["dofs"] <= DEFAULT_MAX_DOFS and size["bytes"] < 2 * GB


# ---- progress while a mesh is built --------------------------------------------------------------

def test_mesh_builders_log_their_size_first(captured):
    from fem_granular.scenes.collapse.mesh import collapse_mesh
    from fem_granular.scenes.collapse.size import mesh_sizes
    from fem_granular.scenes.vibrocell.problem import cell_mesh

    cell_mesh(_case("vibrocell/walls_V3_gd.yaml"))
    collapse_mesh(**mesh_sizes(_case("collapse/a0p5.yaml")))
    info = [r.getMessage() for r in captured if r.levelno == logging.INFO and "building mesh" in r.getMessage()]
    assert len(info) == 2, info
    assert info[0].startswith("building mesh: 256 cells, about 2,804 dofs, ~")
    assert " MB" in info[1] and "gmsh" in info[1]
