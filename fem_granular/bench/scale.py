"""One scale-out job, run serially or under mpirun by ``bench.scale_out``; rank 0 writes a JSON result.

    python -m fem_granular.bench.scale vibrocell NX NY --json OUT
    python -m fem_granular.bench.scale collapse A H_OVER_D STEPS --json OUT [--case FILE] [--linear]

vibrocell: the 2D cell cases/vibrocell/walls_V3_gd.yaml on an NX x NY mesh, solved to its steady
state from the isothermal atmosphere (the 1D column first). collapse: cases/collapse/a1.yaml's
settings (or --case FILE's) at aspect ratio A and h = H_OVER_D d, stopped after STEPS time steps; --linear
then solves its last Jacobian by each of ``bench.scaling.LINEAR_PATHS``. Each job compiles its
forms once on a small copy first, so the timed part has a warm JIT cache.
"""

import argparse
import json
import time
from pathlib import Path

from mpi4py import MPI

from fem_granular.bench import breakdown, peak_memory_mb
from fem_granular.case import load_case

CASES = Path(__file__).resolve().parents[2] / "cases"


def vibrocell_job(nx, ny, comm):
    from fem_granular.scenes.vibrocell.scene import solve_steady

    case, _ = load_case(CASES / "vibrocell" / "walls_V3_gd.yaml")
    sized = lambda x, y: case.model_copy(update={"mesh": case.mesh.model_copy(update={"cells_x": x, "cells_y": y})})
    solve_steady(sized(6, 24), comm)  # JIT warm (coarser cells do not reach the dissipative-wall steady state)
    comm.Barrier()
    t0 = time.perf_counter()
    problem, stats = solve_steady(sized(nx, ny), comm)
    wall = time.perf_counter() - t0
    # the 2D cell's solver and pseudo-time steps (the 1D column start, a fraction of a second, is
    # in the wall time only)
    return {"job": f"vibrocell walls_V3_gd {nx}x{ny}, steady state from the atmosphere", "dofs": problem.dofs,
            "wall_s": wall, "steps": problem.solver.timings["solves"], "breakdown": breakdown([problem.solver], comm)}


def collapse_job(a, h_over_d, steps, comm, case_file="a1.yaml", linear=False, overrides=()):
    from fem_granular.scenes.collapse.scene import CollapseRun

    case, _ = load_case(CASES / "collapse" / case_file, [f"physics.aspect_ratio={a}", f"mesh.h_over_d={h_over_d}",
                                                         f"time.max_steps={steps}", "output.xdmf=false",
                                                         *overrides])
    warm, _ = load_case(CASES / "collapse" / "a0p5.yaml", ["time.max_steps=2", "output.xdmf=false"])
    CollapseRun(warm, comm).run()  # JIT warm
    comm.Barrier()
    t0 = time.perf_counter()
    runner = CollapseRun(case, comm)
    runner.run()
    wall = time.perf_counter() - t0
    result = {"job": f"collapse {case_file} a = {a:g}, h = {h_over_d:g} d, {steps} steps", "dofs": runner.problem.dofs,
              "wall_s": wall, "steps": runner.stepper.step,
              "breakdown": breakdown([runner.problem.solver], comm, {"setup_s": runner.setup_s})}
    if linear:  # the last state's Jacobian through each linear-solver path (bench scaling)
        from fem_granular.bench.scaling import linear_paths

        result["linear_paths"] = linear_paths(runner.problem.solver)
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m fem_granular.bench.scale")
    parser.add_argument("scene", choices=["vibrocell", "collapse"])
    parser.add_argument("sizes", nargs="+", type=float)
    parser.add_argument("--json", required=True)
    parser.add_argument("--case", default="a1.yaml", help="collapse: the case file under cases/collapse/")
    parser.add_argument("--linear", action="store_true", help="collapse: time the linear-solver paths at the end")
    parser.add_argument("--set", action="append", default=[], help="collapse: a case override KEY=VALUE")
    args = parser.parse_args(argv)
    comm = MPI.COMM_WORLD
    if args.scene == "vibrocell":
        result = vibrocell_job(int(args.sizes[0]), int(args.sizes[1]), comm)
    else:
        result = collapse_job(args.sizes[0], args.sizes[1], int(args.sizes[2]), comm, args.case, args.linear, args.set)
    memory = comm.gather(peak_memory_mb())
    if comm.rank == 0:
        result.update(ranks=comm.size, memory_max_mb=max(memory), memory_total_mb=sum(memory))
        Path(args.json).write_text(json.dumps(result))


if __name__ == "__main__":
    main()
