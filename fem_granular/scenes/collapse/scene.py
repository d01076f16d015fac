"""Run a collapse case: release the column, march to arrest on the shared stepper, diagnose, write.

Each accepted (u, p) step advances the level set with the new velocity, samples the diagnostics
(one CSV row per step) and checks that the state is admissible: granular volume within its bound,
psi bounded, the pile inside the box. The run stops when the granular kinetic energy has fallen
below ``time.arrest_energy`` E_p(0) (docs/collapse.md §3.10), or at ``t_end``.
"""

import logging
import math
import time

import numpy as np
from mpi4py import MPI

from fem_granular.errors import AdmissibilityError
from fem_granular.output.log import Progress
from fem_granular.scenes.collapse.follow import MeshFollower
from fem_granular.scenes.collapse.problem import CollapseProblem
from fem_granular.solve.checkpoint import Checkpointer, rows_from_arrays, rows_to_arrays
from fem_granular.solve.stepping import LocalErrorControl, StepControl, SteppingError, TimeStepper

log = logging.getLogger("fem_granular.collapse")


class CollapseRun:
    """The time loop of one case and its history of diagnostics rows."""

    def __init__(self, case, comm=MPI.COMM_WORLD, on_frame=None, checkpoint=None):
        self.case = case
        self.comm = comm
        t0 = time.perf_counter()
        self.follower = MeshFollower(case) if case.mesh.follow_grains else None
        self.on_mesh = []  # callbacks (problem, mesh index) after the mesh was re-made
        if self.follower is None:
            self.problem = CollapseProblem(case, comm)
        else:
            follower = self.follower
            if checkpoint is not None and checkpoint.resuming:  # the checkpoint's mesh, re-made from its zone
                follower.restore(checkpoint.peek("collapse"))
                zone = follower.zone
            else:
                zone = follower.initial_zone()
            self.problem = CollapseProblem(case, comm, *follower.mesh(zone, comm, follower.checked))
            if not follower.rows:
                follower.record(0, 0.0, self.problem, time.perf_counter() - t0)
        self.setup_s = time.perf_counter() - t0
        self.rows = []
        self.on_frame = on_frame
        self.t_stop = None
        self.next_frame = 0.0
        self.checkpoint = checkpoint
        if checkpoint is not None:
            checkpoint.add_function("psi", self.problem.psi)
            checkpoint.add_part("collapse", self._state, self._restore)

    def _state(self):
        """What the next steps and the outputs need besides the (u, p) history and psi."""
        pb = self.problem
        d = pb.diagnostics
        state = {f"row.{k}": v for k, v in rows_to_arrays(self.rows).items()}
        state.update(t_stop=self.t_stop, next_frame=self.next_frame, volume0=d.volume0, Ep0=d.Ep0,
                     dissipated=d.dissipated)
        state.update(pb.interface.state())
        if self.follower is not None:
            state.update(self.follower.state())
        return state

    def _restore(self, state):
        pb = self.problem
        d = pb.diagnostics
        self.rows[:] = rows_from_arrays({k[4:]: v for k, v in state.items() if k.startswith("row.")})
        self.t_stop, self.next_frame = state["t_stop"], state["next_frame"]
        d.volume0, d.Ep0, d.dissipated = state["volume0"], state["Ep0"], state["dissipated"]
        pb.interface.restore(state)
        pb.update_static_friction()  # (the follower's part was read before the mesh was made)

    def _check(self, row, t):
        diag = self.case.diagnostics
        if abs(row["mass_drift"]) > diag.mass_bound:
            raise AdmissibilityError(f"granular volume drifted by {row['mass_drift']:.3e} at t = {t:.4g} "
                                     f"(bound diagnostics.mass_bound = {diag.mass_bound:g})")
        self.problem.interface.check(row, t, diag)
        if row["far_fraction"] > diag.far_bound:
            raise AdmissibilityError(
                f"{100 * row['far_fraction']:.2g} % of the granular volume reached the coarse far light phase at "
                f"t = {t:.4g} (bound diagnostics.far_bound = {diag.far_bound:g}): the grains go beyond the reach "
                "mesh.far_factor assumed (lower it, or raise mesh.far_distance)")
        width = self.case.box()[0]
        if row["front"] > width - 3 * self.problem.h_fine:
            raise AdmissibilityError(f"the front reached the far wall (r_f = {row['front']:.3g}, box width "
                                     f"{width:.3g}) at t = {t:.4g}; enlarge mesh.width")
        if not all(math.isfinite(v) for v in row.values()):
            raise AdmissibilityError(f"non-finite diagnostics at t = {t:.4g}: {row}")

    def _psi_range(self):
        values = self.problem.psi.x.array[: self.problem.Q.dofmap.index_map.size_local]
        return (self.comm.allreduce(float(values.min()), op=MPI.MIN),
                self.comm.allreduce(float(values.max()), op=MPI.MAX))

    def record(self, step, t, dt, iterations):
        row = {"step": step, "t": t, "dt": dt, "newton": iterations}
        row.update(self.problem.diagnostics.sample(dt))
        row["psi_min"], row["psi_max"] = self._psi_range()
        self.rows.append(row)
        return row

    def on_step(self, step, t, dt, iterations):
        pb = self.problem
        courant = pb.speed_max() * dt / pb.h_min
        if courant > self.case.time.cfl_limit:
            raise AdmissibilityError(
                f"step {step} (t = {t:.4g}, dt = {dt:.3g}) moved the flow {courant:.3g} cells, above "
                f"time.cfl_limit = {self.case.time.cfl_limit:g}: the time step is too large for the interface "
                "update (keep time.cfl > 0 or lower time.dt_max)")
        pb.advance_interface(dt, {"interface step": step, "t": f"{t:.6g}"})
        row = self.record(step, t, dt, iterations)
        self._check(row, t)
        if self.on_frame is not None and t >= self.next_frame - 1e-12:
            self.on_frame(t)
            every = self.case.diagnostics.fields_every
            self.next_frame = t + every if every > 0 else math.inf
        tm = self.case.time
        if t >= tm.arrest_after and row["Ek_core"] < tm.arrest_energy:
            self.t_stop = t
            log.info("collapse: arrested at t = %.4g (E_k/E_p(0) = %.2e)", t, row["Ek_core"])
            return True
        if self.follower is not None:
            zone = self.follower.due(step, pb.interface.x, pb.speed_max(), dt)
            if zone is not None:
                self.remesh(zone, step, t)
        return False

    def remesh(self, zone, step, t):
        """Go on from step ``step`` on a mesh made around ``zone`` (mesh.follow_grains)."""
        t0 = time.perf_counter()
        old = self.problem
        new = CollapseProblem(self.case, self.comm, *self.follower.mesh(zone, self.comm, step))
        new.take_state(old)
        self.problem = new
        self.stepper.rebind(new.solver, new.history, new.velocity_dofs())
        if self.checkpoint is not None:
            self.checkpoint.add_function("psi", new.psi)
        index = self.follower.record(step, t, new, time.perf_counter() - t0)
        row = self.follower.rows[index]
        log.info("collapse: mesh %d made around the grains at t = %.4g (step %d): %d cells, %d dofs, %.2g s",
                 index, t, step, row["cells"], row["dofs"], row["seconds"])
        for callback in self.on_mesh:
            callback(new, index)

    def run(self):
        case, pb = self.case, self.problem
        tm = case.time
        error = None
        if tm.control == "error" and tm.adaptive:
            error = LocalErrorControl(pb.velocity_dofs(), tm.error_tolerance, tm.error_floor, self.comm,
                                      newton_fraction=tm.newton_fraction)
        control = StepControl(dt=tm.dt, dt_min=tm.dt_min, dt_max=tm.dt_max, adaptive=tm.adaptive,
                              target_iterations=tm.target_iterations, error=error)
        cfl = (lambda: tm.cfl * self.problem.h_min / max(self.problem.speed_max(), 1e-12)) if tm.cfl > 0 else None
        progress = Progress(log, "collapse", every=max(1, int(0.1 / tm.dt_max)), t_end=case.end_time())
        self.stepper = TimeStepper(pb.solver, pb.history, control, tm.scheme, t_end=case.end_time(),
                                   on_step=self.on_step, cfl_cap=cfl, progress=progress, max_steps=tm.max_steps,
                                   checkpoint=self.checkpoint)
        if self.checkpoint is not None and self.checkpoint.resuming:
            self.checkpoint.restore()
        else:
            pb.initial_state()
            self.record(0, 0.0, 0.0, 0)
            if self.on_frame is not None:
                self.on_frame(0.0)
                self.next_frame = case.diagnostics.fields_every or math.inf
        t0 = time.perf_counter()
        try:
            self.stepper.run()
        except SteppingError as error:
            reg = case.regularisation
            raise AdmissibilityError(
                f"the time step collapsed: {error}. With delta = {reg.delta:g} and eta_max = {reg.eta_max:g} the "
                "yield term's Jacobian is near singular in static zones (docs/collapse.md §4.2): raise "
                "regularisation.delta or lower regularisation.eta_max") from error
        self.solve_s = time.perf_counter() - t0
        if self.t_stop is None:  # the results are those of a flow still moving: say so where it is read
            log.warning("collapse: not arrested: the run ended by %s at t = %.4g (summary: arrested false, "
                        "finished_by %s)", self.stepper.finished_by, self.stepper.t, self.stepper.finished_by)
        return self


def run(case, run_dir):
    """Solve the case and write its folder's contents; returns the summary's scalar part."""
    from fem_granular.scenes.collapse.report import Report, depth_averaged_outputs

    if case.model == "depth_averaged":
        return depth_averaged_outputs(case, run_dir)
    report = Report(case, run_dir)
    checkpoint = Checkpointer.for_run(run_dir, case)
    runner = CollapseRun(case, comm=run_dir.comm, checkpoint=checkpoint)
    report.attach(runner)
    if checkpoint is not None:
        checkpoint_frames(report, runner, checkpoint)
    try:
        runner.run()
    finally:
        report.write_history(runner)
    return report.finish(runner)


def checkpoint_frames(report, runner, checkpoint):
    """Store every XDMF frame and the thickness profiles with the checkpoints, so a restarted run
    rewrites its XDMF file and profiles.csv whole (frames after the checkpoint are dropped). A run that
    follows the grains rewrites the file of its current mesh: those of earlier meshes are complete."""
    write_frame = runner.on_frame

    def frame(t):
        write_frame(t)
        if report.writer is not None:
            checkpoint.save_frame(len(report.profiles) - 1, t, [target for target, _ in report.writer.targets])

    def state():
        profiles = report.profiles
        return {"frames": len(profiles), "t": np.array([p[0] for p in profiles]),
                "r": profiles[0][1] if profiles else np.zeros(0),
                "thickness": np.array([p[2] for p in profiles]), "thickness_psi": np.array([p[3] for p in profiles]),
                "frame_mesh": np.array(report.frame_mesh, dtype=np.int64)}

    def restore(saved):
        count = saved["frames"]
        report.profiles[:] = [(t, saved["r"], saved["thickness"][i], saved["thickness_psi"][i])
                              for i, t in enumerate(saved["t"].tolist())]
        report.frame_mesh[:] = saved.get("frame_mesh", np.zeros(count, dtype=np.int64)).tolist()
        if report.writer is not None:
            targets = [target for target, _ in report.writer.targets]
            for index in range(count):
                if report.frame_mesh[index] != report.mesh_index:
                    continue
                t = checkpoint.load_frame(index, targets)
                if t is None:
                    log.warning("restart: frame %d was not stored (output.xdmf was off): %s lacks it", index,
                                report.writer.stem + ".xdmf")
                    continue
                for target in targets:
                    report.writer.file.write_function(target, t)
        checkpoint.drop_frames_from(count)

    runner.on_frame = frame
    checkpoint.add_part("report", state, restore)
