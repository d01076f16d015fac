"""Independent peer solver of the incline BVP (docs/incline.md §3, §6.1), without FEniCS.

Two references for the dimensionless 1D problem on y in [0, 1]:

* :func:`solve_reference`: ``scipy.integrate.solve_bvp`` on the first-order system y' = f(y) with state
  (u, tau, n[, T, T'[, e]]), where tau is the bracket of (46) (:func:`closures.shear_stress`). It serves
  as the CI cross-check of the FEM code and as the "peer" of the work-precision benchmark.
* :func:`laminar_quadrature`: the exact laminar limit of docs/incline.md §3.7 (T = 0, S_1 = 0) by
  high-accuracy IVP quadrature.

All physics comes from :mod:`fem_granular.scenes.incline.closures`; this module only arranges the
closures into a first-order system. The one derivative that is not a closure,
d(normal_stress)/dT = chi n (1 - n) (normal_stress is affine in T), is checked against the closure in
the tests. The Jacobian handed to ``solve_bvp`` is computed by complex-step differentiation of that
same system, so it is exact to rounding and needs no hand-typed derivative.

This module must not import dolfinx.
"""

from __future__ import annotations

import copy
import time
import types
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.integrate import solve_bvp, solve_ivp

from fem_granular.scenes.incline import closures as cl
from fem_granular.scenes.incline.case import MODELS, Physics, plane_components

#: State components per model, in the order used by the first-order system.
STATE = {
    "laminar": ("u", "tau", "n"),
    "zero_order": ("u", "tau", "n", "T", "dT"),
    "first_order": ("u", "tau", "n", "T", "dT", "e"),
}

#: The paper's Figures 2-4 parameter sweeps: (figure, model, parameter, values); sigma = 0.9 and
#: varsigma = varsigma' = 0.5 unless swept.
FIGURE_SWEEPS = (
    ("fig2", "zero_order", "sigma", (1.0, 0.9, 0.8)),
    ("fig2", "first_order", "sigma", (1.0, 0.9, 0.8)),
    ("fig3", "zero_order", "varsigma", (0.1, 0.5, 0.9)),
    ("fig3", "first_order", "varsigma", (0.1, 0.5, 0.9)),
    ("fig4", "first_order", "varsigma_prime", (0.1, 0.5, 0.9)),
)

_COMPLEX_STEP = 1e-30


# --------------------------------------------------------------------------------------------------
# parameters


def default_parameters(**overrides: float) -> types.SimpleNamespace:
    """Parameters ``p`` for the closures: the case schema's defaults (docs/incline.md §2.2) with overrides.

    Any key of the incline ``physics`` block but ``model`` may be given; ``theta_deg`` sets
    ``sin_theta`` and ``cos_theta``. Unknown keys raise TypeError.
    """
    allowed = set(Physics.model_fields) - {"model"}
    unknown = set(overrides) - allowed
    if unknown:
        raise TypeError(f"unknown parameter(s) {sorted(unknown)}; known: {sorted(allowed)}")
    return Physics(**overrides).parameters()


def with_parameter(p: Any, name: str, value: float) -> Any:
    """Shallow copy of ``p`` with one parameter changed (``theta_deg`` also updates sin/cos theta)."""
    q = copy.copy(p)
    setattr(q, name, float(value))
    if name == "theta_deg":
        for key, component in plane_components(value).items():
            setattr(q, key, component)
    return q


class _WithoutFriction:
    """View of ``p`` with S_1 = 0, so shear_stress(n, T, 1, view) is the viscous factor Xi_1 M (1 + T)."""

    S_1 = 0.0

    def __init__(self, p: Any):
        self._p = p

    def __getattr__(self, name: str) -> Any:
        return getattr(self._p, name)


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")


# --------------------------------------------------------------------------------------------------
# the first-order system




def shear_rate(n, T, tau, p, newton_iterations: int = 100):
    """Invert tau = shear_stress(n, T, u') for u'.

    For S_1 = 0 shear_stress is linear in u' and the inverse is exact. For S_1 > 0 it is strictly
    increasing in u' (viscous part plus a regularised sign); the root is found by a vectorised Newton
    iteration safeguarded by bisection inside the bracket [(tau - s)/a, (tau + s)/a], with a the
    viscous factor and s = S_1 F(n) the friction bound. Complex inputs (complex-step Jacobian) are
    handled by one Newton step in complex arithmetic from the converged real root, which carries the
    exact first-order perturbation.
    """
    if float(p.S_1) == 0.0:
        return tau / cl.shear_stress(n, T, 1.0, p)

    n_r, T_r, tau_r = (np.real(v) for v in np.broadcast_arrays(n, T, tau))
    a = cl.shear_stress(n_r, T_r, 1.0, _WithoutFriction(p))
    s = p.S_1 * cl.porosity_factor(n_r, p)
    lo = (tau_r - s) / a
    hi = (tau_r + s) / a
    w = np.where(np.abs(tau_r) > s, (tau_r - np.sign(tau_r) * s) / a, 0.0)
    scale = np.abs(hi - lo) + float(p.delta)

    def slope(w_):
        return cl.shear_stress(n_r, T_r, w_ + 1j * _COMPLEX_STEP, p).imag / _COMPLEX_STEP

    for _ in range(newton_iterations):
        r = cl.shear_stress(n_r, T_r, w, p) - tau_r
        lo = np.where(r < 0, w, lo)
        hi = np.where(r > 0, w, hi)
        w_new = w - r / slope(w)
        outside = ~((w_new > lo) & (w_new < hi))
        w_new = np.where(outside, 0.5 * (lo + hi), w_new)
        done = np.all(np.abs(w_new - w) <= 1e-15 * scale)
        w = w_new
        if done:
            break
    else:  # pragma: no cover - the safeguarded iteration always converges well within the limit
        raise RuntimeError("shear-rate inversion did not converge")

    if np.iscomplexobj(n) or np.iscomplexobj(T) or np.iscomplexobj(tau):
        w = w - (cl.shear_stress(n, T, w, p) - tau) / slope(w)
    return w


def rhs(Y, p, model: str):
    """f(y) of y' = f(y) for the state of :data:`STATE` [model]; Y has shape (m, nodes)."""
    tau, n = Y[1], Y[2]  # u itself does not enter the right-hand side
    if model == "laminar":
        T = 0.0 * n
        dT = 0.0 * n
    else:
        T, dT = Y[3], Y[4]
    du = shear_rate(n, T, tau, p)
    dtau = cl.gravity_x(n, p)
    dn = (cl.gravity_y(n, p) - cl.normal_stress_T_slope(n, p) * dT) / cl.normal_stress_slope(n, T, p)
    rows = [du, dtau, dn]
    if model != "laminar":
        e = Y[5] if model == "first_order" else None
        rows += [dT, cl.production(n, T, du, p) - cl.dissipation(model, n, dT, e, p)]
    if model == "first_order":
        rows += [p.kappa * dT]
    return np.array(np.broadcast_arrays(*rows))


def _rhs_jacobian(Y, p, model: str):
    """df/dy by complex step, shape (m, m, nodes)."""
    m = Y.shape[0]
    J = np.empty((m, m, Y.shape[1]))
    for k in range(m):
        Yc = Y.astype(complex)
        Yc[k] += 1j * _COMPLEX_STEP
        J[:, k, :] = rhs(Yc, p, model).imag / _COMPLEX_STEP
    return J


def _boundary_residual(ya, yb, p, model: str):
    """(50): u(0) = sigma, n(0) = n_b, T(0) = T0, e(0) = e0; tau(1) = 0 (u'(1) = 0), T'(1) = 0."""
    plane = cl.plane_conditions(p)
    res = [ya[0] - plane["u"], yb[1], ya[2] - plane["n"]]
    if model != "laminar":
        res += [ya[3] - plane["T"], yb[4]]
    if model == "first_order":
        res += [ya[5] - plane["e"]]
    return np.array(res)


def _boundary_jacobian(model: str):
    m = len(STATE[model])
    Ja = np.zeros((m, m))
    Jb = np.zeros((m, m))
    Ja[0, 0] = 1.0  # u(0)
    Jb[1, 1] = 1.0  # tau(1)
    Ja[2, 2] = 1.0  # n(0)
    if m >= 5:
        Ja[3, 3] = 1.0  # T(0)
        Jb[4, 4] = 1.0  # T'(1)
    if m == 6:
        Ja[5, 5] = 1.0  # e(0)
    return Ja, Jb


# --------------------------------------------------------------------------------------------------
# fields


def _field_dict(p, model: str, u, tau, n, T, dT, e) -> dict:
    nu = p.nu_m * n
    diss = cl.dissipation(model, n, dT, e, p)
    return dict(
        u=u,
        du=shear_rate(n, T, tau, p),
        tau=tau,
        n=n,
        nu=nu,
        porosity=1 - nu,
        T=T,
        dT=dT,
        e=e,
        tke=cl.turbulent_kinetic_energy(n),
        dissipation=diss,
    )


@dataclass
class ReferenceSolution:
    """One ``solve_bvp`` solution.

    ``sol`` is scipy's dense output (C1 cubic interpolant of the state), ``y`` the final mesh nodes.
    ``fields(y)`` evaluates u, du, tau, n, nu = nu_m n, porosity = 1 - nu, T, dT, e, tke = (n - 1)^2
    and the model's dissipation (zero-order xi T'^2, first-order n e, laminar 0). T and dT are zero for
    the laminar model; e is NaN where the model has no e.
    """

    model: str
    sol: Callable
    y: np.ndarray
    niter: int
    nodes: int
    status: int
    message: str
    wall_s: float
    p: Any = field(repr=False, default=None)

    def state(self, y) -> dict:
        yy = np.asarray(y, dtype=float)
        Y = self.sol(yy.ravel())
        return {name: Y[k].reshape(yy.shape) for k, name in enumerate(STATE[self.model])}

    def fields(self, y) -> dict:
        s = self.state(y)
        n = s["n"]
        zero = np.zeros_like(n)
        T = s.get("T", zero)
        dT = s.get("dT", zero)
        e = s.get("e", np.full_like(n, np.nan))
        return _field_dict(self.p, self.model, s["u"], s["tau"], n, T, dT, e)


def _default_guess(p, model: str, nodes: int = 41):
    """Laminar-like linear guess: u from sigma to sigma - 2.7, n from n_b to 0.8 n_b, tau = -G_x sin
    theta n_b (1 - y), T from T0 linearly down, e = e0 + kappa (T - T0)."""
    y = np.linspace(0.0, 1.0, nodes)
    plane = cl.plane_conditions(p)
    nb, T0 = plane["n"], plane["T"]
    n = nb * (1 - 0.2 * y)
    cols = [p.sigma - 2.7 * y, -p.G_x * p.sin_theta * nb * (1 - y), n]
    if model != "laminar":
        T = T0 * (1 - 0.9 * y)
        cols += [T, np.full_like(y, -0.9 * T0)]
    if model == "first_order":
        cols += [plane["e"] + p.kappa * (T - T0)]
    return y, np.array(cols)


def _guess_from(guess, p, model: str):
    """Initial mesh and state from a previous solution (any model; missing fields from the default)."""
    if isinstance(guess, ReferenceSolution) and guess.model == model:
        return guess.y.copy(), guess.sol(guess.y)
    y = guess.y.copy() if isinstance(guess, ReferenceSolution) else np.linspace(0.0, 1.0, 201)
    f = guess.fields(y)
    cols = [f["u"], f["tau"], f["n"]]
    if model != "laminar":
        if np.any(f["T"] != 0):
            cols += [f["T"], f["dT"]]
        else:
            _, Yd = _default_guess(p, "zero_order", y.size)
            cols += [Yd[3], Yd[4]]
    if model == "first_order":
        plane = cl.plane_conditions(p)
        cols += [plane["e"] + p.kappa * (cols[3] - plane["T"])]
    return y, np.array(cols)


def solve_reference(p, model: str, tol: float = 1e-8, max_nodes: int = 200000, guess=None) -> ReferenceSolution:
    """Solve the incline BVP for ``model`` with ``solve_bvp`` (residual tolerance ``tol``).

    ``guess`` may be a previous :class:`ReferenceSolution` (continuation), or a
    :class:`LaminarQuadrature`; by default a laminar-like linear guess is used.
    Raises RuntimeError if ``solve_bvp`` fails or the solution leaves the well-posed range G_n < 0.
    """
    _check_model(model)
    if guess is None:
        x0, Y0 = _default_guess(p, model)
    else:
        x0, Y0 = _guess_from(guess, p, model)
    Ja, Jb = _boundary_jacobian(model)

    t0 = time.perf_counter()
    res = solve_bvp(
        lambda x, Y: rhs(Y, p, model),
        lambda ya, yb: _boundary_residual(ya, yb, p, model),
        x0,
        Y0,
        fun_jac=lambda x, Y: _rhs_jacobian(Y, p, model),
        bc_jac=lambda ya, yb: (Ja, Jb),
        tol=tol,
        max_nodes=max_nodes,
    )
    wall = time.perf_counter() - t0
    if res.status != 0:
        raise RuntimeError(
            f"solve_bvp failed for model {model!r} (tol={tol:g}): status {res.status}: {res.message}"
        )
    Y = res.y
    T = Y[3] if model != "laminar" else 0.0 * Y[2]
    G_n = cl.normal_stress_slope(Y[2], T, p)
    if not np.all(G_n < 0):
        raise RuntimeError(f"model {model!r}: normal_stress_slope G_n >= 0 somewhere (max {G_n.max():.3g}); (47) ill posed")
    return ReferenceSolution(
        model=model,
        sol=res.sol,
        y=res.x,
        niter=int(res.niter),
        nodes=int(res.x.size),
        status=int(res.status),
        message=str(res.message),
        wall_s=wall,
        p=copy.copy(p),
    )


def solve_sweep(p, model: str, parameter: str, values: Sequence[float], tol: float = 1e-8, guess=None, **kwargs):
    """Solve for each value of ``parameter`` in turn, each solve continued from the previous one.

    Returns the list of :class:`ReferenceSolution` (in the order of ``values``).
    """
    out = []
    for v in values:
        sol = solve_reference(with_parameter(p, parameter, v), model, tol=tol, guess=guess, **kwargs)
        out.append(sol)
        guess = sol
    return out


def solve_figure_sweeps(p=None, tol: float = 1e-8, continuation: bool = True, **kwargs) -> dict:
    """All sweeps of :data:`FIGURE_SWEEPS`; returns {(figure, model, parameter): [solutions]}.

    With ``continuation`` every solve but the first of each sweep starts from the previous one;
    without it every solve starts from the default guess.
    """
    p = default_parameters() if p is None else p
    out = {}
    for fig, model, parameter, values in FIGURE_SWEEPS:
        if continuation:
            out[(fig, model, parameter)] = solve_sweep(p, model, parameter, values, tol=tol, **kwargs)
        else:
            out[(fig, model, parameter)] = [
                solve_reference(with_parameter(p, parameter, v), model, tol=tol, **kwargs) for v in values
            ]
    return out


# --------------------------------------------------------------------------------------------------
# exact laminar limit (docs/incline.md §3.7)


@dataclass
class LaminarQuadrature:
    """Laminar limit by quadrature: ``n_sol`` (forward IVP from n(0) = n_b) gives n; ``back_sol``
    (backward IVP from y = 1 of (n, tau, V), tau(1) = 0, V' = tau / (Xi_1 M(n)), V(1) = 0) gives tau
    and u = sigma + V(y) - V(0)."""

    model: str
    n_sol: Callable
    back_sol: Callable
    V0: float
    p: Any = field(repr=False, default=None)
    wall_s: float = 0.0

    def fields(self, y) -> dict:
        yy = np.asarray(y, dtype=float)
        flat = yy.ravel()
        n = self.n_sol(flat)[0].reshape(yy.shape)
        B = self.back_sol(flat)
        tau = B[1].reshape(yy.shape)
        u = (self.p.sigma + B[2] - self.V0).reshape(yy.shape)
        zero = np.zeros_like(n)
        return _field_dict(self.p, "laminar", u, tau, n, zero, zero, np.full_like(n, np.nan))


def laminar_quadrature(p, rtol: float = 1e-12) -> LaminarQuadrature:
    """Exact laminar solution (T = 0) of docs/incline.md §3.7 for S_1 = 0, by DOP853 IVPs with dense output.

    n: n' = gravity_y(n) / normal_stress_slope(n, 0), n(0) = n_b (the differentiated (47)).
    tau = -int_y^1 gravity_x(n) ds, integrated backward from tau(1) = 0 so that it keeps its relative
    accuracy near the surface; u = sigma + int_0^y tau / (Xi_1 M(n)) ds.
    """
    if float(p.S_1) != 0.0:
        raise ValueError("laminar_quadrature needs S_1 = 0 (closed-form shear inversion)")
    t0 = time.perf_counter()
    opts = dict(method="DOP853", rtol=rtol, dense_output=True)

    def f_n(y, Y):
        n = Y[0]
        return [cl.gravity_y(n, p) / cl.normal_stress_slope(n, 0.0, p)]

    fwd = solve_ivp(f_n, (0.0, 1.0), [cl.n_b(p)], atol=1e-3 * rtol, **opts)
    if not fwd.success:
        raise RuntimeError(f"laminar_quadrature: n IVP failed: {fwd.message}")
    n1 = float(fwd.y[0, -1])

    def f_back(y, Y):
        n, tau = Y[0], Y[1]
        return [
            cl.gravity_y(n, p) / cl.normal_stress_slope(n, 0.0, p),
            cl.gravity_x(n, p),
            tau / cl.shear_stress(n, 0.0, 1.0, p),
        ]

    scale = np.array([1.0, p.G_x, 10.0])
    back = solve_ivp(f_back, (1.0, 0.0), [n1, 0.0, 0.0], atol=1e-3 * rtol * scale, **opts)
    if not back.success:
        raise RuntimeError(f"laminar_quadrature: tau/u IVP failed: {back.message}")
    V0 = float(back.y[2, -1])
    return LaminarQuadrature(
        model="laminar", n_sol=fwd.sol, back_sol=back.sol, V0=V0, p=copy.copy(p), wall_s=time.perf_counter() - t0
    )
