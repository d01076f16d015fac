"""The collapse gates, on synthetic points (the sweeps themselves are `fem-granular bench collapse`)."""

from pathlib import Path

import pytest

from fem_granular.bench.collapse import gate, slope, thickness_trend
from fem_granular.scenes.collapse.case import lube_runout


def rows(factor=1.0, exponent_small=1.0, a_values=(0.5, 1.0, 2.0, 5.0, 8.0)):
    out = []
    for a in a_values:
        law = lube_runout(a)
        value = factor * law * (a ** (exponent_small - 1.0) if a <= 1.25 else 1.0)
        out.append({"a": a, "runout": value, "runout_lube": law, "mass_drift": 1e-14})
    return out


def test_slopes_of_the_law_itself():
    assert slope([(0.5, lube_runout(0.5)), (1.0, lube_runout(1.0))]) == pytest.approx(1.0)
    assert slope([(5.0, lube_runout(5.0)), (8.0, lube_runout(8.0))]) == pytest.approx(0.5)


def test_thickness_trend_of_the_law_itself_and_of_a_radius_law():
    law = [(a, lube_runout(a)) for a in (5.0, 8.0)]
    # Lube's excess ~ a^1/2 thickens the deposits by 9.8 % from a = 5 to 8: the change the bound 0.5 needs
    _, _, change, lube, needed = thickness_trend(*law, 0.5)
    assert change == pytest.approx(9.82, abs=0.01) and lube == pytest.approx(change) and needed == pytest.approx(change)
    # r_inf = 1.88 sqrt(a) r0 (the solver's radius law) keeps the mean thickness, where the bound 0.62 needs +1.1 %
    m1, m2, change, _, needed = thickness_trend(*[(a, 1.88 * a ** 0.5 - 1.0) for a in (5.0, 8.0)], 0.62)
    assert m1 == pytest.approx(1 / 1.88 ** 2) and change == pytest.approx(0.0, abs=1e-12)
    assert needed == pytest.approx(1.13, abs=0.01)


def test_gate_passes_a_uniformly_low_prefactor_inside_the_band():
    assert gate(rows(0.7))[0]


@pytest.mark.parametrize("bad", [dict(factor=0.55), dict(factor=1.7), dict(exponent_small=1.3)])
def test_gate_fails_outside_the_band_or_off_slope(bad):
    assert not gate(rows(**bad))[0]


def test_gate_fails_on_mass_drift():
    points = rows(0.9)
    points[1]["mass_drift"] = 0.01
    assert not gate(points)[0]


def _finished_runs(folder, which, factor=lambda a: 0.8, height=lambda a: 0.6):
    """summary.json files as a sweep's case files leave them, with runouts at ``factor(a)`` of Lube's law."""
    import json

    from fem_granular.bench.collapse import ROOT, SWEEPS
    from fem_granular.case import load_case

    sweep = ROOT / "cases" / "collapse" / SWEEPS[which].path
    for a, name in SWEEPS[which].cases.items():
        run = folder / Path(name).stem
        run.mkdir(parents=True)
        runout = factor(a) * lube_runout(a)
        case = load_case(sweep, [f"physics.aspect_ratio={a:g}"])[0].model_dump(mode="json")
        (run / "summary.json").write_text(json.dumps({"case": case,
            "runout": runout, "final_height": height(a), "t_stop": 4.0, "mass_drift": 1e-14, "runout_half_d": runout,
            "runout_two_d": runout, "runout_depth_averaged": 1.2 * runout, "final_height_depth_averaged": 0.6,
            "h_over_d": 1.5,
            "column_factor": 3.0 if a == 5.0 else 1.0, "steps": 100, "dofs": 1000, "wall_s": 1.0}))


@pytest.mark.parametrize("factor_8, passes", [(1.0, True), (1.2, False)])  # 1.2: large-a slope 0.89
def test_the_seed_scale_is_reported_not_gated(tmp_path, factor_8, passes):
    from fem_granular.bench.collapse import gate_part

    _finished_runs(tmp_path / "sweep", "seed", lambda a: 0.8 * (factor_8 if a == 8.0 else 1.0))
    rows, passed, lines = gate_part(tmp_path / "out", lambda line: None, source=tmp_path / "sweep", which="seed")
    assert [r["a"] for r in rows] == [0.5, 1.0, 2.0, 5.0, 8.0] and passed is None
    assert any("Not gated" in line for line in lines)
    assert any("a >= 3" in line and line.endswith("pass" if passes else "FAIL") for line in lines)  # reported
    assert any("| 5 | 1.5 (4.5 d above the band) |" in line for line in lines)  # column 3 h = 4.5 d
    assert not (tmp_path / "out" / "runs").exists()  # nothing was run again
    assert any("mean thickness" in line and "+9.8 %" in line for line in lines)


def test_a_run_of_another_case_is_no_point_of_the_gate(tmp_path):
    """A finished run whose resolved case differs from the sweep point's (here a coarser mesh at a = 1) is left
    out and named, and the gate fails for the point it lacks; a result-neutral key (the title) may differ."""
    import json

    from fem_granular.bench.collapse import gate_part

    _finished_runs(tmp_path / "lab", "lab", lambda a: 0.9, _lab_height)
    for name, change in (("a1", ("mesh", "h_over_d", 2.5)), ("a2", ("title", None, "renamed"))):
        path = tmp_path / "lab" / name / "summary.json"
        summary = json.loads(path.read_text())
        block, key, value = change
        if key is None:
            summary["case"][block] = value
        else:
            summary["case"][block][key] = value
        path.write_text(json.dumps(summary))
    rows, passed, lines = gate_part(tmp_path / "out", lambda line: None, source=tmp_path / "lab", which="lab")
    assert 1.0 not in [r["a"] for r in rows] and 2.0 in [r["a"] for r in rows] and passed is False
    assert any("another case" in line and "a = 1 (mesh.h_over_d: run 2.5, sweep 5.0)" in line for line in lines)


def test_a_resumed_run_counts_its_earlier_segments(tmp_path):
    import json

    from fem_granular.bench.collapse import gate_part

    _finished_runs(tmp_path / "lab", "lab", lambda a: 0.9, _lab_height)
    path = tmp_path / "lab" / "a8" / "summary.json"
    summary = json.loads(path.read_text())
    summary["restart"] = {"step": 445, "elapsed_s_before": 1524.0}
    path.write_text(json.dumps(summary))
    rows, _, _ = gate_part(tmp_path / "out", lambda line: None, source=tmp_path / "lab", which="lab")
    assert {r["a"]: r["wall_s"] for r in rows}[8.0] == 1525.0


def _lab_height(a):
    return a if a <= 0.7 else 0.8


@pytest.mark.parametrize("factor, passes", [(lambda a: 0.9, True), (lambda a: 0.7, False),
                                            (lambda a: 0.9 * (1.1 if a == 12.0 else 1.0), False)])
def test_the_lab_gate_reads_its_case_files_runs(tmp_path, factor, passes):
    """A runout 0.9 x Lube everywhere passes; 0.7 x leaves the band; 10 % scatter at a = 12 widens the large-a
    exponent's interval past 0.08."""
    from fem_granular.bench.collapse import gate_part

    _finished_runs(tmp_path / "lab", "lab", factor, _lab_height)
    rows, passed, lines = gate_part(tmp_path / "out", lambda line: None, source=tmp_path / "lab", which="lab")
    assert [r["a"] for r in rows] == [0.5, 0.75, 1.0, 1.25, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0]
    assert passed is passes, "\n".join(lines)
    assert any(line.startswith("Gate (") for line in lines)
    assert not (tmp_path / "out" / "runs").exists()


def test_the_stored_reference_matches_the_full_bench_case():
    """A case key added since the stored fine reference was computed must be left out of its
    fingerprint at its neutral value (bench.collapse._LATER_KEYS), or the full bench solves it
    again (19 min)."""
    from fem_granular.bench.collapse import DATA, FULL_REFERENCE, _case, _fingerprint

    assert (DATA / f"collapse_reference_{_fingerprint(_case(False, FULL_REFERENCE))}.json").exists()


def test_the_stored_peer_reference_matches_the_peer_case():
    """The peer chart's reference (fem_granular with Basilisk's max floor at h = 0.7 d) is stored too."""
    from fem_granular.bench.collapse import DATA, PEER_REFERENCE, _case, _fingerprint

    assert (DATA / f"collapse_reference_{_fingerprint(_case(False, PEER_REFERENCE))}.json").exists()


def test_basilisks_rows_are_its_stored_runs():
    """The peer chart's Basilisk points: the stored axisymmetric a = 1 levels with this machine's wall time."""
    from fem_granular.bench.collapse import basilisk_rows

    rows = basilisk_rows()
    assert [r["setting"] for r in rows] == ["2^7 cells", "2^8 cells"]
    assert rows[0]["wall_s"] < rows[1]["wall_s"] and rows[1]["dofs"] == 3 * 256 ** 2
    assert rows[1]["runout"] == pytest.approx(1.0999, abs=1e-3) and rows[1]["final_height"] == pytest.approx(0.5701,
                                                                                                          abs=1e-3)


def test_deposit_law_plot_draws_the_points(tmp_path):
    from fem_granular.scenes.collapse.report import deposit_law_plot

    png = tmp_path / "deposit_law.png"
    deposit_law_plot(png, [(a, 0.8 * lube_runout(a), 0.6) for a in (0.5, 1.0, 2.0, 5.0, 8.0)], "synthetic")
    assert png.stat().st_size > 1000


def test_each_lab_sweep_point_is_its_case_file():
    """The lab sweep at aspect ratio a resolves to the same case as the file lab/a<a>.yaml (the title aside),
    so the sweep's runs and the case files' runs are the same runs. (The seed-scale case files are not
    sweep_a.yaml's points: their meshes and CFL differ, docs/collapse_study.md, studies 16, 19 and 21.)"""
    from fem_granular.bench.collapse import ROOT, SWEEPS
    from fem_granular.case import load_case

    sweep = SWEEPS["lab"]
    folder = ROOT / "cases" / "collapse"
    for a, name in sweep.cases.items():
        point = load_case(folder / sweep.path, [f"physics.aspect_ratio={a:g}"])[0].model_dump(exclude={"title"})
        alone = load_case(folder / name)[0].model_dump(exclude={"title"})
        assert point == alone, name


def test_bench_refuses_a_gate_for_other_scenes(cli):
    result = cli(["bench", "incline", "--gate", "lab"])
    assert result.returncode == 2 and "only the collapse" in result.stderr


@pytest.mark.parametrize("factor, code", [(0.9, 0), (0.7, 1)])
def test_bench_gate_only_reads_a_folder_and_exits_on_the_verdict(cli, tmp_path, factor, code):
    _finished_runs(tmp_path / "lab", "lab", lambda a: factor, _lab_height)
    result = cli(["bench", "collapse", "--gate", "lab", "--from", tmp_path / "lab", "-o", tmp_path / "out"])
    assert result.returncode == code, result.stderr
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Gate (PASSED)" in report if code == 0 else "Gate (FAILED)" in report
    assert "Cheapest adequate model per a" in report and "work-precision" not in report.lower()
    assert (tmp_path / "out" / "runout_law.png").stat().st_size > 1000 and (tmp_path / "out" / "gate.csv").exists()


def _path_row(case, path, wall, runout, height, goal=None):
    return {"case": case, "label": case, "path": path, "wall_s": wall, "runout": runout, "final_height": height,
            "runout_tolerance": 0.02, "height_tolerance": 0.01, "goal": goal, "steps": 10, "newton_iterations": 30,
            "dofs": 1000}


def test_paths_verdict_needs_both_the_speed_up_and_the_accuracy():
    """bench collapse --paths: a new path meets its case's goal only when it is fast enough and within the
    runout and height tolerances of the reference; the finer reference only reports the reference's own error."""
    from fem_granular.bench.collapse_paths import _compare, _lines

    rows = [_path_row("fast", "reference", 80.0, 2.0, 0.5), _path_row("fast", "local error", 10.0, 2.03, 0.503, 8.0),
            _path_row("off", "reference", 80.0, 2.0, 0.5), _path_row("off", "local error", 10.0, 2.05, 0.5, 8.0),
            _path_row("slow", "reference", 80.0, 2.0, 0.5), _path_row("slow", "local error", 20.0, 2.0, 0.5, 8.0),
            _path_row("slow", "reference, dt_max 0.01", 160.0, 2.1, 0.5),
            _path_row("mesh", "reference", 80.0, 2.0, 0.5),
            _path_row("mesh", "grain-following mesh", 40.0, 2.0, 0.5, 8.0)]
    _compare(rows)
    verdicts = {r["case"]: r["met"] for r in rows if "met" in r}
    assert verdicts == {"fast": True, "off": False, "slow": False, "mesh": False}  # (mesh: 2x of 8x)
    slow = rows[5]
    assert slow["speed_up"] == pytest.approx(4.0) and slow["runout_change_finer"] == pytest.approx(2.0 / 2.1 - 1)
    table = "\n".join(_lines(rows, "load 0", 1.0, quick=False))
    assert table.count("NOT met") == 3 and "+1.50 % (2 %)" in table and "8x" in table
