"""Each design on a closed loop whose answer is known."""

import math

import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.studies.sweep import (
    FAST,
    Grid,
    LocalSensitivity,
    Loop,
    Morris,
    OneAtATime,
    Sobol,
    Study,
)

x1, t = sp.symbols("x1 t")
# A first-order loop that simulates in a few tens of milliseconds. Actuator 1
# fails at t = 100 s, far beyond every horizon here: its stuck value provably
# has no effect on any run.
MODEL = hf.StrictFeedbackModel(x=[x1], phi=[x1], beta=[1, 1], b_sign=[1, 1], t=t)
SHORT = dict(t_final=0.2, n_points=21)


@pytest.fixture(scope="module")
def loop():
    return Loop(MODEL, a=[0.5], c=[2.0], gain={"name": "constant", "g": 1.0}, Gamma=1.0,
                Gamma_k=1.0, reference=sp.sin(t), x0=[0.3],
                failures=[Stuck(at=100.0, value=1.0), None])


def linear(response, params):
    """A metric linear in plant.a[0]: dM/da = 3 whatever the loop does."""
    return 3.0 * params["plant.a[0]"]


def additive(response, params):
    """M = a + 2 x0: with a, x0 uniform on [0, 1], S1 = ST = (1/5, 4/5)."""
    return params["plant.a[0]"] + 2.0 * params["plant.x0[0]"]


def e_at_start(response, params):
    """e(0) = x0 - y_r(0) = x0 exactly: dM/dx0 = 1, normalised sensitivity 1."""
    return float(response.outputs["e"][0])


def test_one_at_a_time_varies_each_parameter_alone(loop):
    design = OneAtATime({"controller.c[0]": [1.0, 2.0, 4.0], "plant.a[0]": [0.1, 0.2]})
    runs = design.runs(loop)
    assert [v for v, _ in runs] == [{"controller.c[0]": 1.0}, {"controller.c[0]": 2.0},
                                    {"controller.c[0]": 4.0}, {"plant.a[0]": 0.1},
                                    {"plant.a[0]": 0.2}]
    result = Study(loop, design, functions=[linear], **SHORT).run(engine="serial",
                                                                 progress=False)
    sweep_a = result.table[result.table["group"] == "plant.a[0]"]
    np.testing.assert_allclose(sweep_a["linear"], [0.3, 0.6], rtol=1e-15)
    # the other parameter's sweep ran at the loop's value a = 0.5
    np.testing.assert_allclose(result.table["linear"][:3], 1.5, rtol=1e-15)


def test_grid_is_the_full_factorial(loop):
    design = Grid({"controller.c[0]": [1.0, 2.0], "plant.a[0]": [0.1, 0.2, 0.3]})
    runs = [v for v, _ in design.runs(loop)]
    assert len(runs) == 6
    assert {(r["controller.c[0]"], r["plant.a[0]"]) for r in runs} == {
        (c, a) for c in (1.0, 2.0) for a in (0.1, 0.2, 0.3)}


def test_local_sensitivity_of_linear_metrics_is_analytic(loop):
    design = LocalSensitivity(["plant.a[0]", "plant.x0[0]", "failure1.value"],
                              rel_step=1e-2)
    study = Study(loop, design, functions=[linear, e_at_start],
                  outputs=["linear", "e_at_start"], **SHORT)
    # the solver tolerance is set well below the step
    assert study.solver_options()["rtol"] == pytest.approx(1e-6)
    result = study.run(engine="serial", progress=False)
    lin, e0 = result.analysis["linear"], result.analysis["e_at_start"]
    assert lin["plant.a[0]"]["derivative"] == pytest.approx(3.0, rel=1e-12)
    assert lin["plant.a[0]"]["normalised"] == pytest.approx(1.0, rel=1e-12)
    assert lin["plant.a[0]"]["resolved"] and lin["plant.a[0]"]["tolerance_ok"]
    assert e0["plant.x0[0]"]["derivative"] == pytest.approx(1.0, rel=1e-12)
    assert e0["plant.x0[0]"]["normalised"] == pytest.approx(1.0, rel=1e-12)
    # a parameter without effect: zero, and flagged as below the solver noise
    assert e0["failure1.value"]["derivative"] == 0.0
    assert not e0["failure1.value"]["resolved"]
    assert "noise floor" in e0["failure1.value"]["note"]


def test_local_sensitivity_says_when_the_tolerance_is_not_below_the_step(loop):
    design = LocalSensitivity(["plant.a[0]"], rel_step=1e-2, rtol=1e-3, atol=1e-6)
    study = Study(loop, design, functions=[linear], outputs=["linear"], **SHORT)
    result = study.run(engine="serial", progress=False)
    entry = result.analysis["linear"]["plant.a[0]"]
    assert not entry["tolerance_ok"]
    assert "rtol = 0.001 is not well below the step" in entry["note"]


def test_morris_elementary_effects_are_exact_for_a_linear_metric(loop):
    design = Morris({"plant.a[0]": (0.0, 2.0), "failure1.value": (-1.0, 1.0)},
                    trajectories=4, seed=3)
    result = Study(loop, design, functions=[linear], outputs=["linear", "ise"],
                   **SHORT).run(engine="serial", progress=False)
    assert len(result.table) == 4 * 3
    lin = result.sensitivity("linear")
    # SALib's effects are per unit of the normalised range: 3 * (2 - 0)
    assert lin.loc["plant.a[0]", "mu_star"] == pytest.approx(6.0, rel=1e-12)
    assert lin.loc["plant.a[0]", "sigma"] == pytest.approx(0.0, abs=1e-12)
    ise = result.sensitivity("ise")
    assert ise.loc["failure1.value", "mu_star"] == 0.0
    assert ise.loc["plant.a[0]", "mu_star"] > 0.0


def test_sobol_gives_an_inert_parameter_zero_indices(loop):
    design = Sobol({"controller.c[0]": (1.0, 3.0), "failure1.value": (-1.0, 1.0)}, n=8)
    result = Study(loop, design, **SHORT).run(engine="serial", progress=False)
    assert len(result.table) == 8 * (2 + 2)
    s = result.sensitivity("ise")
    assert s.loc["failure1.value", "S1"] == 0.0
    assert s.loc["failure1.value", "ST"] == 0.0
    assert s.loc["controller.c[0]", "ST"] > 0.5
    assert {"S1_conf", "ST_conf"} <= set(s.columns)


def test_sobol_indices_of_an_additive_metric_match_the_analytic_values(loop):
    design = Sobol({"plant.a[0]": (0.0, 1.0), "plant.x0[0]": (0.0, 1.0)}, n=64, seed=1)
    result = Study(loop, design, functions=[additive], outputs=["additive"],
                   t_final=0.02, n_points=3).run(engine="serial", progress=False)
    s = result.sensitivity("additive")
    exact = {"plant.a[0]": 0.2, "plant.x0[0]": 0.8}
    for name, value in exact.items():
        for index in ("S1", "ST"):
            # within the bootstrap interval, and never far off in absolute terms
            err = abs(s.loc[name, index] - value)
            assert err <= max(s.loc[name, f"{index}_conf"], 0.02) and err < 0.15


def test_fast_gives_an_inert_parameter_a_near_zero_index(loop):
    design = FAST({"controller.c[0]": (1.0, 3.0), "failure1.value": (-1.0, 1.0)},
                  n=33, M=2)
    with pytest.warns(UserWarning, match="FAST confidence intervals"):
        result = Study(loop, design, **SHORT).run(engine="serial", progress=False)
    s = result.sensitivity("ise")
    assert abs(s.loc["failure1.value", "S1"]) < 1e-2
    assert s.loc["controller.c[0]", "S1"] > 0.9


def test_an_analysis_with_failed_runs_says_so(loop):
    design = Morris({"plant.a[0]": (0.0, 1.0)}, trajectories=2)

    def nan_metric(response, params):
        return math.nan

    result = Study(loop, design, functions=[nan_metric], outputs=["nan_metric"],
                   **SHORT).run(engine="serial", progress=False)
    assert "non-finite 'nan_metric'" in result.analysis["nan_metric"]["error"]
    with pytest.raises(ValueError, match="No sensitivity of 'nan_metric'"):
        result.sensitivity("nan_metric")


@pytest.mark.parametrize("make, match", [
    (lambda: Sobol({"plant.a[0]": (0.0, 1.0)}, n=12), "power of 2"),
    (lambda: FAST({"plant.a[0]": (0.0, 1.0)}, n=16, M=2), r"n > 4 M\^2 = 16"),
    (lambda: Morris({"plant.a[0]": (1.0, 0.0)}), "low < high"),
    (lambda: OneAtATime({"plant.a[0]": []}), "non-empty sequence"),
    (lambda: LocalSensitivity(["plant.a[0]"], rel_step=2.0),
     r"'rel_step' parameter of LocalSensitivity must be a finite float > 0.0 and < 1.0"),
    # every keyword, named, whatever its kind (inf was an OverflowError, -1 taken)
    (lambda: Morris(BOUNDS, trajectories=float("inf")), "'trajectories' .* an integer >= 2"),
    (lambda: Morris(BOUNDS, levels=5), "'levels' parameter of Morris must be an even"),
    (lambda: Morris(BOUNDS, seed=-1), "'seed' parameter of Morris must be an integer >= 0"),
    (lambda: Sobol(BOUNDS, conf_level=1.5), "'conf_level' parameter of Sobol must be a "
                                            "finite float > 0.0 and < 1.0"),
    (lambda: FAST(BOUNDS, num_resamples=0), "'num_resamples' parameter of FAST must be an "
                                            "integer >= 1"),
    (lambda: Sobol(BOUNDS, second_order="yes"), "'second_order' .* True or False"),
    (lambda: FAST(BOUNDS, M=0), "'M' parameter of FAST must be an integer >= 1"),
    (lambda: LocalSensitivity(["plant.a[0]"], at=[1.0]), "'at' parameter .* a dict"),
    (lambda: LocalSensitivity([1]), "'parameters' parameter .* names"),
    (lambda: LocalSensitivity(["plant.a[0]"], rtol=0.0), "'rtol' .* float > 0.0"),
])
def test_bad_designs_are_refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# What a study checks before it runs reads a design without listing its runs
# (count, Design.size from the numbers of values alone, values_by_name,
# probe_runs, iter_runs one by one). Each is checked here against the runs the
# design makes, and the sizes against the formulas of the designs' docstrings
# and the length of SALib's own sample matrices.
BOUNDS = {"plant.a[0]": (0.1, 1.0), "controller.c[0]": (1.0, 3.0),
          "plant.x0[0]": (-0.5, 0.5)}
LISTED = {"controller.c[0]": [1.0, 2.0, 4.0], "plant.a[0]": [0.3, 0.1],
          "adaptation.Gamma": [0.5, 0.05, 5.0, 1.0]}


def _designs():
    return [OneAtATime(LISTED), Grid(LISTED), Morris(BOUNDS, trajectories=3, levels=4),
            Sobol(BOUNDS, n=8), Sobol(BOUNDS, n=4, second_order=True),
            FAST(BOUNDS, n=17, M=2)]


@pytest.mark.parametrize("design", _designs(), ids=lambda d: type(d).__name__)
def test_a_design_read_without_its_list_of_runs_agrees_with_its_runs(design, loop):
    runs = design.runs(loop)
    assert list(design.iter_runs(loop)) == runs
    assert design.count() == len(runs)
    listed = getattr(design, "values", None)  # a design of bounds takes no values
    counts = [len(v) for v in listed.values()] if listed else [2] * len(BOUNDS)
    options = design._options() if hasattr(design, "_options") else {}
    assert type(design).size(counts, **options) == len(runs)
    seen = {}
    for values, _ in runs:
        for n, v in values.items():
            seen.setdefault(n, set()).add(v)
    assert {n: set(v) for n, v in design.values_by_name(loop).items()} == seen
    probes = design.probe_runs(loop, max_builds=4)
    assert all(p in [dict(v) for v, _ in runs] for p in probes)  # real runs only
    for n, vals in seen.items():  # each parameter's ends are among the probes
        probed = {p[n] for p in probes if n in p}
        assert {min(vals), max(vals)} <= probed, n


def test_the_sizes_are_the_docstrings_formulas_and_salibs_matrices():
    k = len(BOUNDS)
    grid = [[a, c, g] for a in LISTED["controller.c[0]"] for c in LISTED["plant.a[0]"]
            for g in LISTED["adaptation.Gamma"]]  # the last name varies fastest
    assert [list(v.values()) for v, _ in Grid(LISTED).iter_runs(None)] == grid
    assert OneAtATime(LISTED).count() == 3 + 2 + 4
    cases = [(Morris(BOUNDS, trajectories=3), 3 * (k + 1)),
             (Sobol(BOUNDS, n=8), 8 * (k + 2)),
             (Sobol(BOUNDS, n=4, second_order=True), 4 * (2 * k + 2)),
             (FAST(BOUNDS, n=17, M=2), 17 * k)]
    for design, expected in cases:
        assert design.count() == expected == len(design.samples())


def test_a_grid_of_four_million_runs_is_read_without_listing_them():
    import tracemalloc

    big = Grid({"controller.c[0]": list(np.linspace(1.0, 3.0, 2000)),
                "plant.a[0]": list(np.linspace(0.1, 1.0, 2000))})
    tracemalloc.start()
    try:
        assert big.count() == 4_000_000
        probes = big.probe_runs(None)
        first = next(big.iter_runs(None))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert first == ({"controller.c[0]": 1.0, "plant.a[0]": 0.1}, "grid")
    # the ends of each parameter, the other at its first value: three runs of the grid
    assert sorted(tuple(p.values()) for p in probes) == [(1.0, 0.1), (1.0, 1.0), (3.0, 0.1)]
    assert peak < 1_000_000, peak  # 4e6 dicts would take about a gigabyte
