#!/usr/bin/env python3
"""How much the added viscosity floor eta_min |gamma_dot| carries in a collapse run (docs/collapse_study.md,
study 21): per output frame of RUN/fields.h5, its share of the granular dissipation and the fraction of
flowing grains where it exceeds 1/4, 1/2 and 1 times the mu(I) stress.

    .venv/bin/python scripts/floor_share.py RUN_DIR

|gamma_dot| comes from each cell's I and pressure (I = |gamma_dot| d* / sqrt(phi p_+)), psi and p are
averaged over the cell's vertices, the weight is the cell's area (times r in axisymmetric runs).
"""

import sys

import h5py
import numpy as np

from fem_granular.case.loader import load_case
from fem_granular.scenes.collapse.rheology import parameter_values, parameters, pressure_floor, viscosity_floor


def main(run):
    case, _ = load_case(f"{run}/case.yaml")
    values = parameter_values(case.physics, case.regularisation)  # the run's own d*, phi, p_min and eta_min
    d_star, phi, p_min = values["d_star"], values["phi"], values["p_min"]
    floor = parameters(**values)  # the floor's form and eta_min
    axisymmetric = case.physics.geometry == "axisymmetric"
    f = h5py.File(f"{run}/fields.h5", "r")
    X, T = f["Mesh/mesh/geometry"][:], f["Mesh/mesh/topology"][:]
    a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    weight = area * ((a[:, 0] + b[:, 0] + c[:, 0]) / 3 if axisymmetric else 1.0)
    floor_total = total = 0.0
    for key in sorted(f["Function/I"], key=lambda k: float(k.replace("_", "."))):
        I, mu = f[f"Function/I/{key}"][:, 0], f[f"Function/mu_I/{key}"][:, 0]
        p = f[f"Function/pressure/{key}"][:, 0][T].mean(axis=1)
        grains = weight * np.clip(f[f"Function/psi/{key}"][:, 0][T].mean(axis=1), 0.0, 1.0)
        p_plus = pressure_floor(p, p_min)
        gamma_dot = I * np.sqrt(phi * p_plus) / d_star
        tau_mu, tau_floor = mu * p_plus, viscosity_floor(gamma_dot, floor) * gamma_dot
        d_mu, d_floor = (grains * tau_mu * gamma_dot).sum(), (grains * tau_floor * gamma_dot).sum()
        flowing = grains * (gamma_dot > 0.1)
        ratio = tau_floor / np.maximum(tau_mu, 1e-300)
        above = [flowing[ratio > s].sum() / max(flowing.sum(), 1e-300) for s in (0.25, 0.5, 1.0)]
        floor_total, total = floor_total + d_floor, total + d_mu + d_floor
        print(f"t = {float(key.replace('_', '.')):6.2f}  floor share of the dissipation "
              f"{d_floor / max(d_mu + d_floor, 1e-300):.2f}  flowing grains with eta_min|gamma_dot| > 1/4, 1/2, 1 "
              f"x mu p: {above[0]:.2f} {above[1]:.2f} {above[2]:.2f}")
    print(f"all frames: floor share of the dissipation {floor_total / max(total, 1e-300):.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
