"""The output layer: line profiles reproduce the element polynomials; the run folder is atomic."""

import json

import numpy as np
import pytest

from fem_granular.output.profiles import LineProfile
from fem_granular.output.run_dir import NonFiniteResult, RunDirectory


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_line_profile_is_exact_for_element_polynomials(degree):
    vertices = np.sort(np.r_[0.0, np.random.default_rng(1).uniform(0, 1, 9), 1.0])
    nodes = [vertices[0]]
    for a, b in zip(vertices[:-1], vertices[1:]):
        nodes += list(a + (b - a) * np.linspace(0, 1, degree + 1)[1:])
    y = np.array(nodes)
    poly = np.polynomial.Polynomial(np.arange(1.0, degree + 2))
    profile = LineProfile(y, poly(y), degree)
    x = np.linspace(0, 1, 37)
    assert np.allclose(profile.at(x), poly(x), atol=1e-11)
    assert np.allclose(profile.derivative_at_nodes(), poly.deriv()(y), atol=1e-8)


def test_run_directory_appears_only_when_finished(tmp_path):
    final = tmp_path / "run"
    run = RunDirectory(final)
    run.write_csv("a.csv", {"x": [1.0, 2.0], "y": [np.float64(0.5), 3]})
    assert not final.exists() and (tmp_path / "run.partial" / "a.csv").exists()
    run.finish({"value": np.float64(1.5), "none": None})
    assert not (tmp_path / "run.partial").exists()
    assert json.loads((final / "summary.json").read_text()) == {"value": 1.5, "none": None}
    assert (final / "a.csv").read_text().splitlines() == ["x,y", "1.0,0.5", "2.0,3"]


def test_a_non_finite_summary_is_a_failure_not_a_result(tmp_path):
    final = tmp_path / "run"
    run = RunDirectory(final)
    with pytest.raises(NonFiniteResult, match="profile.1"):
        run.finish({"value": 1.0, "profile": [0.0, np.float64("nan")]})
    assert not final.exists() and not (run.staging / "summary.json").exists()


def test_failed_run_keeps_the_previous_result(tmp_path):
    final = tmp_path / "run"
    RunDirectory(final).finish({"first": 1})
    run = RunDirectory(final)
    run.fail(RuntimeError("diverged"))
    assert json.loads((final / "summary.json").read_text()) == {"first": 1}
    assert "diverged" in (tmp_path / "run.partial" / "FAILED.txt").read_text()
