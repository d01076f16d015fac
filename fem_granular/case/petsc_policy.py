"""Which PETSc options a case file may set: an allow-list of option families, checked in Python.

A case file is data. PETSc options can do more than tune a solver: ``pc_type python`` with
``pc_python_type mod.Class`` imports a module by name, ``*_monitor :FILE`` and ``*_view :FILE``
open (and truncate) any file, ``options_file`` reads further options, ``on_error_attach_debugger``
starts a program, ``-help`` and ``log_view`` print or write at exit. So ``solver.petsc_options``
takes only the families below, and each value is checked here, before PETSc sees it
(``validate`` then has no side effect):

- type choices (``snes_type``, ``ksp_type``, ``pc_type``, ...) from a fixed list of built-in types:
  never ``python`` or ``shell``;
- numbers (tolerances, iteration counts, MUMPS's ``mat_mumps_icntl_N`` / ``cntl_N``) and flags;
- monitors and views (``snes_monitor``, ``ksp_converged_reason``, ``snes_view``, ...) with no
  value, or a stdout format (``::ascii_info_detail``): they print to the log, never to a file;
- the same KSP/PC families under the sub-solver prefixes ``fieldsplit_<name>_``, ``sub_``,
  ``mg_levels_[N_]``, ``mg_coarse_``, ``redundant_``.

:func:`check` returns the options unchanged or raises ValueError naming the key, the value and what
is allowed. The list is documented in docs/user_guide.md §5 ("What is refused").
"""

import difflib
import math
import re

SNES_TYPES = ("newtonls", "newtontr", "ksponly", "nrichardson", "ngmres", "anderson", "qn", "ncg", "vinewtonrsls",
              "vinewtonssls")
LINESEARCH_TYPES = ("bt", "basic", "none", "l2", "secant", "cp", "nleqerr", "bisection")
KSP_TYPES = ("preonly", "gmres", "fgmres", "lgmres", "dgmres", "pgmres", "gcr", "cg", "cr", "minres", "bcgs", "bcgsl",
             "ibcgs", "fbcgs", "tfqmr", "richardson", "chebyshev", "lsqr")
PC_TYPES = ("lu", "ilu", "cholesky", "icc", "jacobi", "pbjacobi", "vpbjacobi", "bjacobi", "asm", "gasm", "sor",
            "eisenstat", "gamg", "hypre", "ml", "mg", "fieldsplit", "lsc", "none", "svd", "redundant", "telescope", "hmg")
SOLVER_PACKAGES = ("mumps", "superlu_dist", "superlu", "petsc", "umfpack", "cholmod", "klu")

TYPE_CHOICES = {
    "snes_type": SNES_TYPES,
    "snes_linesearch_type": LINESEARCH_TYPES,
    "snes_norm_schedule": ("none", "always", "initialonly", "finalonly", "initialfinalonly"),
    "ksp_type": KSP_TYPES,
    "ksp_norm_type": ("none", "preconditioned", "unpreconditioned", "natural", "default"),
    "ksp_pc_side": ("left", "right", "symmetric"),
    "pc_type": PC_TYPES,
    "pc_factor_mat_solver_type": SOLVER_PACKAGES,
    "pc_factor_mat_ordering_type": ("natural", "nd", "1wd", "rcm", "qmd", "rowlength", "amd", "metisnd"),
    "pc_factor_shift_type": ("none", "nonzero", "positive_definite", "inblocks"),
    "pc_fieldsplit_type": ("additive", "multiplicative", "symmetric_multiplicative", "special", "schur", "gkb"),
    "pc_fieldsplit_schur_fact_type": ("diag", "lower", "upper", "full"),
    "pc_fieldsplit_schur_precondition": ("self", "selfp", "user", "a11", "full"),
    "pc_gamg_type": ("agg", "geo", "classical"),
    "pc_hypre_type": ("boomeramg", "pilut", "parasails", "euclid", "ams", "ads"),
    "pc_asm_type": ("basic", "restrict", "interpolate", "none"),
    "pc_mg_type": ("multiplicative", "additive", "full", "kaskade"),
    "pc_mg_cycle_type": ("v", "w"),
    "mat_superlu_dist_rowperm": ("NOROWPERM", "LargeDiag_MC64", "LargeDiag_AWPM"),
    "mat_superlu_dist_colperm": ("NATURAL", "MMD_AT_PLUS_A", "MMD_ATA", "METIS_AT_PLUS_A", "PARMETIS"),
}
REAL = ("snes_rtol", "snes_atol", "snes_stol", "snes_divergence_tolerance", "snes_trtol", "snes_linesearch_damping",
        "snes_linesearch_minlambda", "snes_linesearch_maxlambda", "snes_linesearch_maxstep", "snes_linesearch_rtol",
        "snes_linesearch_atol", "snes_linesearch_ltol", "ksp_rtol", "ksp_atol", "ksp_divtol",
        "pc_factor_shift_amount", "pc_factor_zeropivot", "pc_factor_fill", "pc_gamg_threshold", "pc_sor_omega",
        "pc_jacobi_fixdiagonal", "pc_hypre_boomeramg_strong_threshold", "pc_fieldsplit_gkb_tol")
INTEGER = ("snes_max_it", "snes_max_funcs", "snes_max_fail", "snes_max_linear_solve_fail", "snes_lag_jacobian",
           "snes_lag_preconditioner", "snes_linesearch_max_it", "snes_linesearch_order", "ksp_max_it",
           "ksp_gmres_restart", "pc_factor_levels", "pc_asm_overlap", "pc_gamg_agg_nsmooths", "pc_gamg_coarse_eq_limit",
           "pc_mg_levels", "pc_bjacobi_blocks", "pc_hypre_boomeramg_max_iter", "pc_hypre_boomeramg_max_levels",
           "pc_sor_its", "pc_fieldsplit_gkb_maxit", "mat_superlu_dist_iterrefine")
FLAG = ("snes_force_iteration", "snes_lag_jacobian_persists", "snes_lag_preconditioner_persists",
        "snes_error_if_not_converged", "ksp_initial_guess_nonzero", "ksp_error_if_not_converged",
        "ksp_gmres_modifiedgramschmidt", "pc_fieldsplit_detect_saddle_point", "pc_factor_nonzeros_along_diagonal",
        "pc_factor_reuse_ordering", "pc_factor_reuse_fill", "mat_superlu_dist_equil", "mat_superlu_dist_replacetinypivot",
        "mat_superlu_dist_statprint")
PRINTING = ("snes_monitor", "snes_monitor_short", "snes_converged_reason", "snes_view", "snes_linesearch_monitor",
            "ksp_monitor", "ksp_monitor_short", "ksp_monitor_true_residual", "ksp_converged_reason", "ksp_view")
"""Monitors and views: printed to stdout (the log) by rank 0; PETSc would also take a file name."""

MUMPS_ICNTL_REFUSED = {1: "an output stream (a Fortran unit: a file fort.N)", 2: "an output stream",
                       3: "an output stream", 22: "out-of-core factorisation (writes files to MUMPS's temporary folder)"}
MUMPS = re.compile(r"^mat_mumps_(icntl|cntl)_(\d+)$")
NESTED = re.compile(r"^(fieldsplit_[A-Za-z0-9]+_|sub_|mg_levels_(\d+_)?|mg_coarse_|redundant_)")
STDOUT_FORMAT = re.compile(r"^(ascii)?::[a-z_]+$")
"""A viewer value that names only a format (type ascii, empty file name): stdout."""

TOLERANCE_CAP = {"snes_rtol": 1e-3, "snes_atol": 1e-3, "ksp_rtol": 0.5}
"""Largest accepted: a looser nonlinear tolerance lets a solve that has not converged pass."""

_KINDS = {**{k: "type" for k in TYPE_CHOICES}, **{k: "real" for k in REAL}, **{k: "integer" for k in INTEGER},
          **{k: "flag" for k in FLAG}, **{k: "print" for k in PRINTING}}

_ACTS = ((re.compile(r"python|_dll|dlopen|shell"), "it loads code by name"),
         (re.compile(r"options_file|options_monitor|options_left|^help|^version"),
          "it reads further options or prints at exit"),
         (re.compile(r"debugger|^on_error|^stop_for_debugger|^start_in"), "it starts another program"),
         (re.compile(r"^log|^malloc|^memory|^info|^history|_draw|^draw|^viewer|_lg|_vtk|_hdf5|_binary|_matlab|"
                     r"_save|_dump|^objects"), "it writes files or draws windows"))


def _why_refused(base):
    return next((why for pattern, why in _ACTS if pattern.search(base)), None)


def allowed_names():
    """Every option name accepted without a sub-solver prefix (MUMPS's by pattern)."""
    return sorted(_KINDS) + ["mat_mumps_icntl_N", "mat_mumps_cntl_N"]


def _number(key, value, integer):
    """A finite number from an int/float or a numeric string (YAML reads 1e-8 as a string)."""
    if isinstance(value, bool) or value is None:
        raise ValueError(f"{key} = {value!r}: needs {'an integer' if integer else 'a number'}")
    try:
        number = int(value) if integer and not isinstance(value, float) else float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key} = {value!r}: needs {'an integer' if integer else 'a number'}") from None
    if integer and isinstance(value, float) and not value.is_integer():
        raise ValueError(f"{key} = {value!r}: needs an integer")
    if not math.isfinite(number):
        raise ValueError(f"{key} = {value!r}: needs a finite number")
    return number


def check_option(key, value):
    """Refuse (ValueError with the key, the value and what is allowed) an option a case may not set."""
    if not isinstance(key, str) or not re.fullmatch(r"[a-z0-9_]+", key):
        raise ValueError(f"{key!r}: a PETSc option name is lower-case letters, digits and '_' (no leading dash, "
                         "no prefix)")
    base, nested = key, False
    while (match := NESTED.match(base)) and len(base) > match.end():
        base, nested = base[match.end():], True
    why = _why_refused(base)
    mumps = MUMPS.match(base)
    kind = _KINDS.get(base) or ("mumps" if mumps else None)
    if kind is None or (nested and base.startswith("snes_")):
        reason = f"refused: {why}" if why else "not an option a case file may set"
        close = difflib.get_close_matches(base, allowed_names(), n=3, cutoff=0.75)
        hint = f" (did you mean {', '.join(close)}?)" if close and not why else ""
        raise ValueError(f"{key} = {value!r}: {reason}{hint}; allowed: the solver families snes_*, ksp_*, pc_*, "
                         "mat_mumps_icntl_N/cntl_N and mat_superlu_dist_* of docs/user_guide.md §5, also under "
                         "fieldsplit_<name>_, sub_, mg_levels_ and mg_coarse_")
    if kind == "type":
        choices = TYPE_CHOICES[base]
        if not isinstance(value, str) or value not in choices:
            why = " (a Python or shell type loads code)" if str(value).lower() in ("python", "shell") else ""
            raise ValueError(f"{key} = {value!r}: not an allowed type{why}; allowed: {', '.join(choices)}")
    elif kind in ("real", "integer"):
        number = _number(key, value, kind == "integer")
        cap = TOLERANCE_CAP.get(base)
        if kind == "real" and base.endswith(("tol", "_rtol", "_atol", "_stol")) and number < 0:
            raise ValueError(f"{key} = {value!r}: a tolerance is >= 0")
        if cap is not None and number > cap:
            raise ValueError(f"{key} = {value!r}: at most {cap:g} (a looser tolerance accepts a solve that has not "
                             "converged)")
    elif kind == "flag":
        if value is not None and not isinstance(value, bool):
            raise ValueError(f"{key} = {value!r}: a flag takes true, false or no value (null)")
    elif kind == "print":
        if not (value is None or value == "" or (isinstance(value, str) and STDOUT_FORMAT.match(value))):
            raise ValueError(f"{key} = {value!r}: prints to the log only: give no value (null) or a format such as "
                             "'::ascii_info_detail'; a file or another viewer is refused (a case file writes only "
                             "into its run folder)")
    else:  # MUMPS
        which, number = mumps.group(1), int(mumps.group(2))
        if which == "icntl" and number in MUMPS_ICNTL_REFUSED:
            raise ValueError(f"{key} = {value!r}: refused: ICNTL({number}) is {MUMPS_ICNTL_REFUSED[number]}; "
                             "mat_mumps_icntl_4 sets MUMPS's verbosity")
        if not 1 <= number <= 60:
            raise ValueError(f"{key} = {value!r}: MUMPS has no {which.upper()}({number})")
        _number(key, value, which == "icntl")


def check(options):
    """``options`` unchanged when every one is allowed; else ValueError for the first that is not."""
    for key, value in options.items():
        check_option(key, value)
    return options
