"""Outputs of a collapse run: diagnostics.csv (every step), profiles.csv, XDMF series, PNGs, summary scalars."""

import logging
import math

import numpy as np
import ufl

from fem_granular.bench.collapse_gate import LUBE_RATIO
from fem_granular.output.fields import FieldWriter
from fem_granular.output.plots import COLOURS, plt, save
from fem_granular.scenes.collapse import depth_averaged, forms
from fem_granular.scenes.collapse.case import lube_runout, lube_stop_time
from fem_granular.scenes.collapse.dcm import compare, dcm_deposit
from fem_granular.scenes.collapse.deposit import front_stop_time, mean_thickness, rim_slope
from fem_granular.scenes.collapse.regimes import collapse_regimes
from fem_granular.scenes.collapse.rheology import friction, regularised_inertial_number

log = logging.getLogger("fem_granular.collapse")


def laws(a, geometry="axisymmetric"):
    """The experimental laws at aspect ratio a (docs/collapse.md §3.12, with their [S]/[M] tags)."""
    out = {"runout_lube": lube_runout(a, geometry)}
    out["mean_thickness_lube"] = mean_thickness(a, out["runout_lube"], geometry)  # volume / footprint, in r0
    if geometry == "axisymmetric":
        out["final_height_lube"] = 0.88 * a ** (1.0 / 6.0)  # h_inf/r0, large-a prefactor [M]
        out["final_height_lajeunesse"] = a if a < 0.74 else 0.74  # truncated cone, then saturation [S]
        out["t_stop_lube"] = lube_stop_time(a)
    return out


def mesh_summary(runner):
    """The meshes of a run that follows the grains: how many, their mean size over the steps, the time to make them."""
    follower = runner.follower
    if follower is None:
        return {"follow_grains": False}
    rows = follower.rows
    weights = np.maximum(np.diff([row["step"] for row in rows] + [runner.stepper.step]), 0)
    dofs = np.array([row["dofs"] for row in rows], dtype=float)
    mean = float((weights * dofs).sum() / weights.sum()) if weights.sum() else float(dofs[-1])
    return {"follow_grains": True, "meshes": len(rows), "dofs_mean": mean, "dofs_max": int(dofs.max()),
            "remesh_s": follower.remesh_s,
            "field_files": [fields_file(i) for i in range(len(rows))] if runner.case.output.xdmf else []}


def fields_file(mesh_index):
    """The XDMF file of a run's mesh ``mesh_index`` (0: the only one, unless the mesh follows the grains)."""
    return "fields.xdmf" if mesh_index == 0 else f"fields_mesh{mesh_index:03d}.xdmf"


def _time_mean(rows, name):
    return sum(row[name] * row["dt"] for row in rows) / max(rows[-1]["t"], 1e-300)


class Report:
    def __init__(self, case, run_dir):
        self.case, self.run_dir = case, run_dir
        self.writer = None
        self.profiles = []  # (t, r, core thickness, psi thickness)

    def attach(self, runner):
        """Hook the XDMF writer and the profile snapshots to the run's frames (a new XDMF file for each
        mesh a run that follows the grains makes: fields.xdmf, then fields_mesh001.xdmf, ...)."""
        self.mesh_index = 0 if runner.follower is None else len(runner.follower.rows) - 1
        self.frame_mesh = []  # the mesh index of every frame
        self._open_fields(runner.problem, self.mesh_index)
        runner.on_mesh.append(self._open_fields)

        def frame(t):
            if self.writer is not None:
                self.writer.write(t)
            r, thick, smeared = runner.problem.diagnostics.thicknesses()
            self.profiles.append((t, r, thick, smeared))
            self.frame_mesh.append(self.mesh_index)

        runner.on_frame = frame

    def _open_fields(self, pb, index):
        if not self.case.output.xdmf:
            return
        if self.writer is not None:
            self.writer.close()
        geom = pb.geom
        I = regularised_inertial_number(geom.gamma_dot_sq(pb.u), pb.pressure, pb.p)
        core = forms.clamp01(pb.psi)
        fields = {"velocity": ufl.as_vector((pb.u[0], pb.u[1])), "pressure": pb.pressure, "psi": pb.psi,
                  "I": core * I, "mu_I": core * friction(I, pb.p)}
        self.writer = FieldWriter(self.run_dir.path(fields_file(index)), pb.mesh, fields, cell_fields=("I", "mu_I"))
        self.mesh_index = index

    def write_history(self, runner):
        self._write_rows("diagnostics.csv", runner.rows)

    def _write_rows(self, name, rows):
        """A CSV of equal-keyed dicts, one line each (nothing without rows)."""
        if rows:
            self.run_dir.write_csv(name, {k: [row[k] for row in rows] for k in rows[0]})

    def finish(self, runner):
        case, run_dir = self.case, self.run_dir
        pb = runner.problem
        last = runner.rows[-1]
        if not self.profiles or self.profiles[-1][0] < last["t"]:
            runner.on_frame(last["t"])
        if self.writer is not None:
            self.writer.close()
        columns = {"t": [], "r": [], "thickness": [], "thickness_psi": []}
        for t, r, thick, smeared in self.profiles:
            for i in range(len(r)):
                columns["t"].append(t)
                columns["r"].append(r[i])
                columns["thickness"].append(thick[i])
                columns["thickness_psi"].append(smeared[i])
        run_dir.write_csv("profiles.csv", columns)
        if runner.follower is not None:
            self._write_rows("meshes.csv", runner.follower.rows)

        a = case.physics.aspect_ratio
        reference = laws(a, case.physics.geometry)
        drift = max(abs(row["mass_drift"]) for row in runner.rows)
        summary = {
            "scene": "collapse", "geometry": case.physics.geometry, "aspect_ratio": a,
            "runout": last["runout"], "final_height": last["height"], "final_height_axis": last["height_axis"],
            "t_stop": runner.t_stop, "arrested": runner.t_stop is not None, "t_final": last["t"],
            "finished_by": "arrest" if runner.t_stop is not None else runner.stepper.finished_by,
            "t_front_stop": front_stop_time([row["t"] for row in runner.rows], [row["front"] for row in runner.rows]),
            "mass_drift": drift, "steps": runner.stepper.step, "rejected_steps": runner.stepper.rejected,
            "newton_iterations": runner.stepper.newton_iterations, "dofs": pb.dofs, **mesh_summary(runner),
            "interface": case.interface.method, "psi_dofs": pb.Q.dofmap.index_map.size_global, "h": pb.h_fine,
            "h_over_d": case.mesh.h_over_d, "column_factor": case.mesh.column_factor,
            "far_factor": case.mesh.far_factor, "box_width": case.box()[0],
            "far_fraction_max": max(row.get("far_fraction", 0.0) for row in runner.rows),
            "d_over_r0": case.physics.d_star, "setup_s": runner.setup_s, "solve_s": runner.solve_s,
            "runout_half_d": last["front_half_d"] - 1.0, "runout_two_d": last["front_two_d"] - 1.0,
            "runout_five_d": last["front_five_d"] - 1.0, "runout_h0_20": last["front_h0_20"] - 1.0,
            "runout_r0_100": last["front_r0_100"] - 1.0, "runout_volume_99": last["front_volume_99"] - 1.0,
            "runout_psi": last["front_psi"] - 1.0, "runout_core": last["front_core"] - 1.0, "fog_fraction": last["fog_fraction"],
            "energy_residual": last["energy_residual"], "Ek_final": last["Ek"],
            # time-averaged share of the grains at I < I_1N (Barker et al. 2015's ill-posed range)
            "ill_posed_fraction_mean": _time_mean(runner.rows, "ill_posed_fraction"),
            "capped_fraction_mean": _time_mean(runner.rows, "capped_fraction"),
            **reference,
            "runout_ratio": last["runout"] / reference["runout_lube"],
            "mean_thickness": mean_thickness(a, last["runout"], case.physics.geometry),
            # seed Fig. 3: free fall of the top, then E_k^z -> E_k^r, then E_k^r decays
            **collapse_regimes(*([row[k] for row in runner.rows] for k in ("t", "height", "Ek_r", "Ek_z")),
                               case.physics.d_star),
        }
        _, r_last, thick_last, _ = self.profiles[-1]
        slope = rim_slope(r_last, thick_last)  # docs/collapse.md §3.12: the rim rests near arctan mu_s
        summary.update(rim_slope=slope, rim_angle_deg=None if slope is None else math.degrees(math.atan(slope)),
                       repose_angle_deg=math.degrees(math.atan(case.physics.mu_s)))
        lacks = case.depth_averaged_lacks()
        cross = None if lacks else run_depth_averaged(case)
        if cross is None:  # no cross-check rather than one of other physics
            summary.update(runout_depth_averaged=None, final_height_depth_averaged=None, t_stop_depth_averaged=None,
                           depth_averaged_skipped=f"the depth-averaged model does not hold {lacks}")
        else:
            summary.update(runout_depth_averaged=cross["runout"], final_height_depth_averaged=cross["final_height"],
                           t_stop_depth_averaged=cross["t_stop"])
        dcm = None
        deposit = dcm_deposit(a, case.physics.geometry)
        if deposit is not None:  # Lagree 2011's contact-dynamics deposit (T5, docs/collapse.md §6.6)
            scalars, dcm = compare(r_last, thick_last, deposit, case.diagnostics.front_thickness * case.physics.d_star)
            summary.update(scalars)
        if case.output.plots and run_dir.comm.rank == 0:
            self._plots(runner, summary, cross, dcm)
        stop = f"arrested at t = {runner.t_stop:.4g}" if runner.t_stop is not None else \
            f"ended by {summary['finished_by']} at t = {last['t']:.4g}"
        log.info("collapse a = %g: runout %.4g r0 (Lube %.3g), final height %.4g r0, %s, %d steps, %d Newton "
                 "iterations, volume drift %.1e", a, last["runout"], reference["runout_lube"], last["height"], stop,
                 runner.stepper.step, runner.stepper.newton_iterations, drift)
        return summary

    def _plots(self, runner, summary, cross, dcm=None):  # dcm: the DCM surface (x, h) or None
        case = self.case
        rows = runner.rows
        title = case.title or f"collapse a = {case.physics.aspect_ratio:g} ({case.physics.geometry})"
        # deposit profile
        fig, ax = plt.subplots(figsize=(7, 3.2))
        picks = self.profiles if len(self.profiles) <= 6 else [self.profiles[i] for i in
                                                                np.linspace(0, len(self.profiles) - 1, 6).astype(int)]
        for i, (t, r, thick, smeared) in enumerate(picks):
            colour = COLOURS[i % len(COLOURS)]
            ax.plot(r, thick, color=colour, label=f"t = {t:.2f}")
            ax.plot(r, smeared, color=colour, linestyle=":", linewidth=0.8)
        if cross is not None:
            ax.plot(cross["r"], cross["h"], color="k", linewidth=0.8, label="depth-averaged, final")
        if dcm is not None:
            ax.plot(*dcm, color="0.45", linewidth=2.0, alpha=0.6,
                    label="contact dynamics, deposit (Lagree 2011)")
        ax.axvline(1.0 + summary["runout_lube"], color="k", linestyle="--", linewidth=0.8,
                   label="Lube 2005 L_inf" if case.physics.geometry == "planar" else "Lube 2004 r_inf")
        ax.set_xlabel("r / r0")
        ax.set_ylabel("thickness / r0")
        ax.set_title(f"{title}: deposit (solid: psi > 1/2, dotted: int psi dz)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        save(fig, self.run_dir.path("deposit.png"))
        # energy history (seed Figure 3)
        t = [row["t"] for row in rows]
        fig, ax = plt.subplots(figsize=(5.5, 3.4))
        for name, label in (("Ek_r", "E_k^r"), ("Ek_z", "E_k^z"), ("Ek_core", "E_k (psi > 1/2)")):
            ax.plot(t, [max(row[name], 1e-12) for row in rows], label=label)
        if summary["free_fall_drop"] > 0:
            ax.axvline(summary["t_free_fall"], color="0.5", linestyle=":", linewidth=0.8,
                       label=f"free fall ends ({summary['free_fall_drop']:.2f} r0)")
        ax.axvline(summary["t_Ek_r_max"], color="0.5", linestyle="--", linewidth=0.8, label="E_k^r peaks")
        ax.set_yscale("log")
        ax.set_ylim(1e-5, 1.0)
        ax.set_xlabel("t / sqrt(r0/g)")
        ax.set_ylabel("E / E_p(0)")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        save(fig, self.run_dir.path("energy.png"))
        runout_law_plot(self.run_dir.path("runout_law.png"),
                        [(case.physics.aspect_ratio, summary["runout"])], case.physics.geometry, title)


def runout_law_plot(path, points, geometry="axisymmetric", title="", band=LUBE_RATIO):
    """Runout against a, with Lube's law and a band of ratios to it (default: the lab-scale gate's)."""
    xs, ys = zip(*points)
    a = np.logspace(np.log10(min(0.3, min(xs))), np.log10(max(12.0, 1.5 * max(xs))), 100)
    law = np.array([lube_runout(x, geometry) for x in a])
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    ax.loglog(a, law, "k-", label="Lube et al." + (" 2004" if geometry == "axisymmetric" else " 2005"))
    ax.fill_between(a, band[0] * law, band[1] * law, color="0.85", label=f"gate [{band[0]:g}, {band[1]:g}] x Lube")
    if geometry == "axisymmetric":
        ax.loglog(a, np.where(a < 0.74, a, 2.0 * np.sqrt(a)), "k:", linewidth=0.8, label="Lajeunesse 2004 [S]")
    ax.loglog(xs, ys, "o", color=COLOURS[3], label="this solver")
    ax.set_xlabel("a = h0/r0")
    ax.set_ylabel("(r_inf - r0)/r0")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    save(fig, path)


def deposit_law_plot(path, points, title=""):
    """The deposits against a (axisymmetric): mean thickness a r0/(1 + runout)^2 and final height, each with
    what the laws give. ``points``: (a, runout, final height) of each run."""
    a = np.logspace(np.log10(0.3), np.log10(30), 200)
    law = {k: np.array([laws(x)[k] for x in a]) for k in ("mean_thickness_lube", "final_height_lube",
                                                          "final_height_lajeunesse")}
    xs, runouts, heights = (np.array(v, dtype=float) for v in zip(*points))
    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.4))
    left.semilogx(a, law["mean_thickness_lube"], "k-", label="implied by Lube et al. 2004's runout")
    left.semilogx(xs, [mean_thickness(x, e) for x, e in zip(xs, runouts)], "o", color=COLOURS[3], label="this solver")
    left.set_ylabel("mean thickness a r0/(1 + runout)^2 / r0")
    right.semilogx(a, law["final_height_lube"], "k-", label="Lube 0.88 a^1/6 [M]")
    right.semilogx(a, law["final_height_lajeunesse"], "k:", label="Lajeunesse 2004 [S]")
    right.semilogx(xs, heights, "o", color=COLOURS[3], label="this solver")
    right.set_ylabel("h_inf / r0")
    for ax in (left, right):
        ax.set_xlabel("a = h0/r0")
        ax.set_ylim(bottom=0.0)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(title, fontsize=9)
    save(fig, path)


def run_depth_averaged(case, widenings=3):
    """The 1D depth-averaged model of the case, to arrest (same arrest and front criteria as the 2D run), in a
    box widened (doubled, up to ``widenings`` times) until the pile stops short of its wall."""
    width = None
    for attempt in range(widenings + 1):
        model = depth_averaged.from_case(case, case.depth_averaged_cells, width)
        try:
            return model.run(t_end=case.end_time(), arrest_energy=case.time.arrest_energy,
                             arrest_after=case.time.arrest_after, front_thickness=case.diagnostics.front_thickness)
        except depth_averaged.BoxTooSmall:
            if attempt == widenings:
                raise
            width = 2.0 * model.width


def depth_averaged_outputs(case, run_dir):
    """A depth-averaged case's folder: history and profile CSVs, deposit and law PNGs, summary scalars."""
    out = run_depth_averaged(case)
    run_dir.write_csv("diagnostics.csv", out["history"])
    run_dir.write_csv("profiles.csv", {"r": out["r"], "thickness": out["h"]})
    a = case.physics.aspect_ratio
    reference = laws(a, case.physics.geometry)
    summary = {"scene": "collapse", "model": "depth_averaged", "geometry": case.physics.geometry, "aspect_ratio": a,
               "runout": out["runout"], "final_height": out["final_height"], "t_stop": out["t_stop"],
               "arrested": out["t_stop"] is not None, "mass_drift": abs(out["mass_drift"]), "steps": out["steps"],
               "newton_iterations": 0, "dofs": 2 * out["cells"], **reference,
               "runout_ratio": out["runout"] / reference["runout_lube"],
               "mean_thickness": mean_thickness(a, out["runout"], case.physics.geometry)}
    if case.output.plots and run_dir.comm.rank == 0:
        title = case.title or f"depth-averaged collapse a = {a:g}"
        fig, ax = plt.subplots(figsize=(7, 3.2))
        ax.plot(out["r"], out["h"], label="final")
        ax.axvline(1.0 + reference["runout_lube"], color="k", linestyle="--", linewidth=0.8, label="Lube 2004 r_inf")
        ax.set_xlabel("r / r0")
        ax.set_ylabel("h / r0")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        save(fig, run_dir.path("deposit.png"))
        runout_law_plot(run_dir.path("runout_law.png"), [(a, out["runout"])], case.physics.geometry, title)
    return summary
