"""The collapse weak form on exact solutions, with rates (docs/collapse.md §6.1: T1 Bagnold, T2 vertical pipe, T3
axisymmetric Stokes, T4 yield).

All three use the scene's own forms (forms.momentum_residual, forms.granular_viscosity) and the
shared NonlinearSolver; only the domain and the boundary data are test-specific.
"""

import basix.ufl
import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.compat import interpolation_points
from fem_granular.scalars import global_scalar
from fem_granular.scenes.collapse import forms
from fem_granular.scenes.collapse import rheology as rh
from fem_granular.scenes.collapse.problem import constants
from fem_granular.solve import NonlinearSolver

COMM = MPI.COMM_WORLD
JOP = dict(mu_s=np.tan(np.radians(20.9)), mu_2=np.tan(np.radians(32.76)), I_0=0.279)


def taylor_hood(msh):
    cell = msh.basix_cell()
    W = fem.functionspace(msh, basix.ufl.mixed_element([basix.ufl.element("Lagrange", cell, 2, shape=(2,)),
                                                        basix.ufl.element("Lagrange", cell, 1)]))
    return W


def velocity_bc(W, msh, marker, values, component=None):
    """Dirichlet data on W.sub(0) (or one component of it) where ``marker`` holds."""
    fdim = msh.topology.dim - 1
    facets = mesh.locate_entities_boundary(msh, fdim, marker)
    sub = W.sub(0) if component is None else W.sub(0).sub(component)
    V, _ = sub.collapse()
    g = fem.Function(V)
    g.interpolate(values)
    return fem.dirichletbc(g, fem.locate_dofs_topological((sub, V), fdim, facets), sub)


def l2(expr, msh, dx):
    return np.sqrt(global_scalar(fem.form(expr * dx)))


# --- T3: axisymmetric (and planar) Stokes with constant viscosity, manufactured solution -----------

def exact_stokes(x, kind):
    """Divergence-free fields from a stream function, with u_r = 0 on the axis and a smooth pressure."""
    r, z = x[0], x[1]
    pi = ufl.pi
    if kind == "axisymmetric":  # s = r^2/2 sin(pi z) cos(pi r/2); u_r = -s_z/r, u_z = s_r/r, written out
        u = ufl.as_vector((-0.5 * r * pi * ufl.cos(pi * z) * ufl.cos(pi * r / 2),
                           ufl.sin(pi * z) * (ufl.cos(pi * r / 2) - pi * r / 4 * ufl.sin(pi * r / 2))))
    else:  # u = (s_z, -s_x), s = x^3/3 sin(pi z) cos(pi x/2): u_x = 0 and sigma_xz = 0 on the symmetry plane
        s = r ** 3 / 3 * ufl.sin(pi * z) * ufl.cos(pi * r / 2)
        u = ufl.as_vector((s.dx(1), -s.dx(0)))
    return u, ufl.cos(pi * r) * ufl.sin(pi * z)


def strong_stokes_force(u, p, eta, geom):
    """f with -div(sigma) = f for sigma = -p 1 + 2 eta D (axisymmetric divergence incl. the hoop stress)."""
    D = ufl.sym(ufl.grad(u))
    sigma = -p * ufl.Identity(2) + 2 * eta * D
    w = geom.weight
    div = ufl.as_vector([ufl.div(w * sigma[i, :]) / w for i in range(2)])
    hoop_stress = -p + 2 * eta * geom.hoop_strain(u)
    div = div - ufl.as_vector((hoop_stress * geom.hoop, 0.0))
    return -div, sigma


def stokes_errors(n, kind):
    msh = mesh.create_unit_square(COMM, n, n, diagonal=mesh.DiagonalType.crossed)
    geom = forms.Geometry(msh, kind)
    W = taylor_hood(msh)
    w = fem.Function(W)
    (u, p), (v, q) = ufl.split(w), ufl.TestFunctions(W)
    x = ufl.SpatialCoordinate(msh)
    u_ex, p_ex = exact_stokes(x, kind)
    eta = 0.7
    f, sigma = strong_stokes_force(u_ex, p_ex, eta, geom)
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 8})
    ds = ufl.Measure("ds", domain=msh, metadata={"quadrature_degree": 8})
    n_vec = ufl.FacetNormal(msh)
    F = forms.momentum_residual(u, p, v, q, geom, dx, 1.0, eta, convection=False, body_force=f)
    # the top z = 1 carries the exact traction; r = 1 and z = 0 the exact velocity; u_r = 0 on the axis
    top = ufl.conditional(ufl.gt(x[1], 1 - 1e-10), 1.0, 0.0)
    F -= top * ufl.inner(sigma * n_vec, v) * geom.weight * ds
    V0, _ = W.sub(0).collapse()
    g = fem.Function(V0)
    g.interpolate(fem.Expression(u_ex, interpolation_points(V0.element)))
    fdim = 1
    msh.topology.create_connectivity(fdim, 2)
    sides = mesh.locate_entities_boundary(msh, fdim, lambda X: np.isclose(X[0], 1) | np.isclose(X[1], 0))
    axis = mesh.locate_entities_boundary(msh, fdim, lambda X: np.isclose(X[0], 0))
    bcs = [fem.dirichletbc(g, fem.locate_dofs_topological((W.sub(0), V0), fdim, sides), W.sub(0))]
    Vr, _ = W.sub(0).sub(0).collapse()
    bcs.append(fem.dirichletbc(fem.Function(Vr), fem.locate_dofs_topological((W.sub(0).sub(0), Vr), fdim, axis),
                               W.sub(0).sub(0)))
    solver = NonlinearSolver(F, w, bcs, name="test_axi_stokes_", petsc_options={"snes_rtol": 1e-10})
    solver.solve()
    uh, ph = w.split()
    return l2(ufl.dot(uh - u_ex, uh - u_ex), msh, dx), l2((ph - p_ex) ** 2, msh, dx)


@pytest.mark.parametrize("kind", ["axisymmetric", "planar"])
def test_stokes_manufactured_solution_rates(kind):
    """T3: P2/P1 errors fall at rate 3 (u) and 2 (p) in L2, with the hoop term in the axisymmetric case."""
    errors = np.array([stokes_errors(n, kind) for n in (4, 8, 16)])
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(rates[:, 0] > 2.8), (errors, rates)
    assert np.all(rates[:, 1] > 1.8), (errors, rates)
    assert errors[-1, 0] < 1e-3


def test_the_hoop_term_matters():
    """Dropping the hoop strain (the planar operator with the r-weight) loses convergence to the axisymmetric solution."""
    msh = mesh.create_unit_square(COMM, 8, 8)
    axi = forms.Geometry(msh, "axisymmetric")
    u_ex, _ = exact_stokes(ufl.SpatialCoordinate(msh), "axisymmetric")
    assert l2(axi.hoop_strain(u_ex) ** 2, msh, ufl.dx) > 0.1
    assert l2((axi.div(u_ex)) ** 2, msh, ufl.dx) < 1e-12  # the field is divergence free only with u_r/r


# --- T2: mu(I) flow down a vertical pipe (axisymmetric) or channel (planar) ------------------------

PIPE_EDGE = 0.75  # the plug's edge r_c = mu_s P / k, on a mesh line of every refinement


def pipe_pressure(kind):
    """The uniform pressure that puts the plug's edge at PIPE_EDGE (k = 1/2 pipe, 1 channel)."""
    return PIPE_EDGE * (0.5 if kind == "axisymmetric" else 1.0) / JOP["mu_s"]


def pipe_flow(nr, kind, delta=1e-2, length=0.25):
    """Steady flow in 0 <= r <= 1, 0 <= z <= length under gravity: no slip at r = 1, u_r = 0 on the
    axis, and on both ends only the exact traction (tau_rz(r), -P), so nothing of the velocity is given.
    Returns (max nodal error of u over max |u_z|, Newton iterations)."""
    msh = mesh.create_rectangle(COMM, [[0.0, 0.0], [1.0, length]], [nr, max(1, nr // 4)])
    P = pipe_pressure(kind)
    values = dict(**JOP, d_star=0.05, phi=0.6, delta=delta, p_min=1e-8, eta_max=1e8, cap_exponent=1.0,
                  floor_exponent=1.0, floor="lagree", eta_min=0.0, alpha=1.9, mu_inf=0.0, law="jop")
    p = constants(msh, rh.derived(values))
    geom = forms.Geometry(msh, kind)
    W = taylor_hood(msh)
    w = fem.Function(W)
    (u, pr), (v, q) = ufl.split(w), ufl.TestFunctions(W)
    eta = forms.granular_viscosity(u, pr, geom, p)
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 6})
    ds = ufl.Measure("ds", domain=msh)
    F = forms.momentum_residual(u, pr, v, q, geom, dx, 1.0, eta, convection=False,
                                body_force=ufl.as_vector((0.0, -1.0)))
    x, n = ufl.SpatialCoordinate(msh), ufl.FacetNormal(msh)
    ends = ufl.conditional(ufl.lt(abs(n[0]), 0.5), 1.0, 0.0)  # z = 0 and z = length
    k = 0.5 if kind == "axisymmetric" else 1.0
    sigma = ufl.as_matrix(((-P, k * x[0]), (k * x[0], -P)))  # the exact stress of the fully developed flow
    F -= ends * ufl.inner(sigma * n, v) * geom.weight * ds
    bcs = [velocity_bc(W, msh, lambda X: np.isclose(X[0], 1.0), lambda X: np.zeros((2, X.shape[1]))),
           velocity_bc(W, msh, lambda X: np.isclose(X[0], 0.0), lambda X: np.zeros(X.shape[1]), component=0)]
    Q, dofs = W.sub(1).collapse()
    w.x.array[dofs] = P  # start from rest at the uniform pressure
    solver = NonlinearSolver(F, w, bcs, name="test_pipe_", petsc_options={"snes_rtol": 1e-11, "snes_atol": 1e-12,
                                                                           "snes_max_it": 60})
    its = solver.solve()
    uh = w.sub(0).collapse()
    r_nodes = uh.function_space.tabulate_dof_coordinates()[:, 0]
    nodal = uh.x.array.reshape(-1, 2)
    exact = rh.vertical_pipe(r_nodes, kind, P, rh.parameters(**values))
    error = np.abs(np.c_[nodal[:, 0], nodal[:, 1] - exact]).max(initial=0.0)
    scale = np.abs(exact).max(initial=0.0)
    return COMM.allreduce(error, op=MPI.MAX) / COMM.allreduce(scale, op=MPI.MAX), its


@pytest.mark.parametrize("kind", ["axisymmetric", "planar"])
def test_vertical_pipe_flow_converges_with_rate(kind):
    """T2: the r-weighted mu(I) operator (plug core, sheared annulus) converges to the exact fully
    developed flow of the regularised law; the nodal error falls at rate >= 2.5."""
    results = [pipe_flow(nr, kind) for nr in (8, 16, 32)]
    errors = np.array([e for e, _ in results])
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(rates > 2.5), (errors, rates)
    assert errors[-1] < 2e-4, errors


# --- T1 / T4: uniform layer on an incline (planar, gravity tilted) --------------------------------

def incline_layer(theta_deg, nz, delta=1e-5, length=0.25, nx=2, d_star=0.05):
    """Steady layer 0 <= z <= 1 on a slope: u on the sides Bagnold's (0 below mu_s), no slip below,
    traction-free top. Returns (max|u|, L2 error of u over z < 0.8 against Bagnold or None, solver its)."""
    msh = mesh.create_rectangle(COMM, [[0.0, 0.0], [length, 1.0]], [nx, nz])
    theta = np.radians(theta_deg)
    values = dict(**JOP, d_star=d_star, phi=0.6, delta=delta, p_min=1e-8, eta_max=1e8, cap_exponent=1.0,
                  floor_exponent=1.0, floor="lagree", eta_min=0.0, alpha=1.9, mu_inf=0.0, law="jop")
    p = constants(msh, rh.derived(values))
    geom = forms.Geometry(msh, "planar")
    W = taylor_hood(msh)
    w = fem.Function(W)
    (u, pr), (v, q) = ufl.split(w), ufl.TestFunctions(W)
    eta = forms.granular_viscosity(u, pr, geom, p)
    gravity = ufl.as_vector((np.sin(theta), -np.cos(theta)))
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 6})
    F = forms.momentum_residual(u, pr, v, q, geom, dx, 1.0, eta, convection=False, body_force=gravity)
    flowing = np.tan(theta) > JOP["mu_s"]
    side = (lambda X: np.vstack([rh.bagnold(X[1], 1.0, theta, **JOP, d_star=d_star, phi=0.6)[0],
                                 0 * X[1]])) if flowing else (lambda X: np.zeros((2, X.shape[1])))
    bcs = [velocity_bc(W, msh, lambda X: np.isclose(X[0], 0) | np.isclose(X[0], length), side),
           velocity_bc(W, msh, lambda X: np.isclose(X[1], 0), lambda X: np.zeros((2, X.shape[1])))]
    # start from rest with the hydrostatic pressure
    Q, dofs = W.sub(1).collapse()
    hydro = fem.Function(Q)
    hydro.interpolate(lambda X: np.cos(theta) * (1 - X[1]))
    w.x.array[dofs] = hydro.x.array
    solver = NonlinearSolver(F, w, bcs, name="test_bagnold_", petsc_options={"snes_rtol": 1e-10, "snes_atol": 1e-12,
                                                                             "snes_max_it": 80})
    its = solver.solve()
    uh = w.sub(0).collapse()
    speed = np.sqrt((uh.x.array.reshape(-1, 2) ** 2).sum(axis=1))
    u_max = COMM.allreduce(float(speed.max()), op=MPI.MAX)
    error = None
    if flowing:
        x = ufl.SpatialCoordinate(msh)
        I_t = JOP["I_0"] * (np.tan(theta) - JOP["mu_s"]) / (JOP["mu_2"] - np.tan(theta))
        depth = 1.0 - x[1]
        exact = 2.0 / 3.0 * I_t / d_star * np.sqrt(0.6 * np.cos(theta)) * (1.0 - depth ** 1.5)
        below = ufl.conditional(ufl.lt(x[1], 0.8), 1.0, 0.0)
        dxe = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 10})
        error = l2(below * ((uh[0] - exact) ** 2 + uh[1] ** 2), msh, dxe) / l2(below * exact ** 2, msh, dxe)
    return u_max, error, its


@pytest.mark.parametrize("theta", [24.0, 25.0])
def test_bagnold_profile_converges_with_rate(theta):
    """T1: the uniform mu(I) layer reproduces the (corrected) Bagnold profile; L2 rate >= 2 below z = 0.8."""
    errors = np.array([incline_layer(theta, nz)[1] for nz in (8, 16, 32)])
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(rates > 2.0), (errors, rates)
    assert errors[-1] < 1e-4, errors


def test_layer_below_mu_s_stays_at_rest():
    """T4 yield: at tan(theta) < mu_s a layer held at rest on its sides creeps only at the
    regularisation's rate, ~ delta (a Newtonian layer would flow in the middle of this 2 x 1 box),
    while above mu_s the uniform layer flows at O(1) speed."""
    still = {delta: incline_layer(18.0, 16, delta=delta, length=2.0, nx=8)[0] for delta in (1e-3, 1e-4)}
    assert still[1e-3] < 2e-3 and still[1e-4] < 2e-4, still
    assert still[1e-3] / still[1e-4] == pytest.approx(10, rel=0.3)  # creep scales with delta
    flowing = incline_layer(24.0, 16)[0]
    assert flowing > 300 * still[1e-3], (flowing, still)
