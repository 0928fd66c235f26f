"""Prescribed performance control against an implementation written here from its equations.

The reference is the paper's tuning-function design for (25) (rho = 2) on
Bechlioulis and Rovithakis' transformed error, written out by hand below
on expression trees (sympy differentiates ``alpha1`` there): the funnel
``rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf``, ``epsilon =
log((1 + e / rho) / (1 - e / rho)) / 2``, ``r = 1 / (rho (1 - e^2 / rho^2))``,
``alpha1 = -c1 epsilon - phi1 a_hat + rho' e / rho``, ``tau1 = r phi1
epsilon``, and step 2 with the coupling ``-r epsilon`` and the partial
derivative of ``alpha1`` in time. Beside the random points and the
trajectory: the loop refuses an initial error outside the funnel, naming
``rho0``; the funnel is held at every output time in Cases 1-3.
"""

import _reference_loop as ref
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.blocks.controllers.prescribed_performance import funnel
from hysteresis_ftc.systems import paper

RHO0, RHO_INF, L = 1.0, 0.01, 1.0


def ppc_controller(rho0=RHO0, rho_inf=RHO_INF, l=L, c1=ref.C1, c2=ref.C2):  # noqa: E741
    """The paper's design on the transformed error of Bechlioulis and Rovithakis."""
    x1, x2, ah, t = ref.x1, ref.x2, ref.a_hat, ref.t
    y0, y1, y2 = sp.symbols("y0 y1 y2", real=True)   # y_r and its derivatives
    rho = (rho0 - rho_inf) * sp.exp(-l * t) + rho_inf
    e = x1 - y0
    eps = sp.log((1 + e / rho) / (1 - e / rho)) / 2
    r = 1 / (rho * (1 - (e / rho) ** 2))
    alpha1 = -c1 * eps - ref.PHI1 * ah + sp.diff(rho, t) * e / rho
    z2 = x2 - y1 - alpha1
    omega2 = ref.PHI2 - sp.diff(alpha1, x1) * ref.PHI1
    tau2 = r * ref.PHI1 * eps + omega2 * z2
    alpha2 = (-r * eps - c2 * z2 - omega2 * ah + y2 + sp.diff(alpha1, x1) * x2
              + sp.diff(alpha1, y0) * y1 + sp.diff(alpha1, ah) * ref.GAMMA * tau2
              + sp.diff(alpha1, t) + ref.high_gain_terms(z2))
    yr = {y0: ref.YR, y1: sp.diff(ref.YR, t), y2: sp.diff(ref.YR, t, 2)}
    omega = [alpha2.subs(yr), ref.BETA1, ref.BETA2]
    k_omega = ref.k1 * omega[0] + ref.k2 * omega[1] + ref.k3 * omega[2]
    return ref.Controller(uc=[k_omega / ref.BETA1, k_omega / ref.BETA2],
                          z_rho=z2.subs(yr), tau=tau2.subs(yr), omega=omega)


def _block(**kw):
    p = paper.PARAMETERS
    return blocks.prescribed_performance_controller(
        paper.model(), c=p["c"], Gamma=p["Gamma"],
        **{"rho0": RHO0, "rho_inf": RHO_INF, "l": L, **kw})


def _inside_the_funnel(values, at, rng):
    """An error drawn inside the funnel: ``x1 = y_r + 0.9 rho(t) U(-1, 1)``."""
    values["x[0]"] = values["yr[0]"] + 0.9 * funnel(at, RHO0, RHO_INF, L) * rng.uniform(-1, 1)


def test_command_and_its_rate_equal_the_reference_at_random_points():
    ref.compare_at_random_points(_block(), ppc_controller(), adjust=_inside_the_funnel)


def test_the_first_error_is_the_transformed_error_and_the_funnel_an_output():
    block = _block()
    rng = np.random.default_rng(5)
    for _ in range(5):
        t = float(rng.uniform(0.0, 10.0))
        values = ref.block_inputs(block, rng, t)
        _inside_the_funnel(values, t, rng)
        got = dict(zip(block.output_labels, block.output(
            t, [], np.array([values[n] for n in block.input_labels]))))
        width = (RHO0 - RHO_INF) * np.exp(-L * t) + RHO_INF
        e = values["x[0]"] - values["yr[0]"]
        assert got["z[0]"] == pytest.approx(0.5 * np.log((1 + e / width) / (1 - e / width)),
                                            rel=1e-12)
        assert got["funnel"] == pytest.approx(width, rel=1e-14)


@pytest.mark.slow
def test_case3_trajectory_equals_the_reference_within_1e_6():
    # a wider final bound than the comparison's 0.01: with rho_inf = 0.01 the
    # loop's gain near the end, about c1 / rho_inf, makes the pure-Python
    # reference take 15 min at these tolerances (40 s here)
    funnel_ = dict(rho_inf=0.05, l=0.5)
    truth, response = ref.trajectory(ppc_controller(**funnel_), paper.closed_loop_case(
        3, controller=_block(**funnel_)))
    gaps = ref.largest_gaps(truth, response)
    assert max(gaps.values()) < 1e-6, gaps


def test_an_initial_error_outside_the_funnel_is_refused_naming_rho0():
    # the paper's x1(0) = 0.3 against y_r(0) = 0: e(0) = 0.3
    with pytest.raises(ValueError, match=r"The 'rho0' parameter of "
                       r"prescribed_performance_controller must be a funnel that holds "
                       r"the loop's initial error: a float > \|e\(0\)\| = \|y\(0\) - "
                       r"y_r\(0\)\| = 0\.3 .* Got 0\.25 instead"):
        paper.closed_loop_case(1, controller=_block(rho0=0.25))
    paper.closed_loop_case(1, controller=_block(rho0=0.31))   # just inside: built


def test_the_funnel_is_a_loop_output():
    loop = paper.closed_loop_case(1, controller=_block())
    r = hf.simulate(loop, 0.2, n_points=21)
    np.testing.assert_allclose(r.outputs["funnel"], funnel(r.time, RHO0, RHO_INF, L),
                               rtol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("case", [1, 2, 3])
def test_the_funnel_holds_at_every_output_time_in_the_papers_cases(case):
    loop = paper.closed_loop_case(case, controller=_block())
    r = hf.simulate(loop, 10.0, n_points=10001, max_steps=200_000)
    e, width = np.abs(np.asarray(r.outputs["e"])), funnel(r.time, RHO0, RHO_INF, L)
    assert np.all(e < width)
    assert np.max(e[r.time >= 9.0]) < RHO_INF          # below the paper's floors


@pytest.mark.slow
def test_the_funnel_holds_under_the_comparisons_other_failures_and_the_steep_actuators():
    # the intermittent and sequential failures of controller_comparison under
    # Bouc-Wen and the backlash-like actuators (the steepest slope), 10 s, the
    # study's 1 ms lag: the smallest margin 1 - |e| / rho over the output times
    # is the start's (|e(0)| = 0.3 against rho0 = 1), and the floor is below rho_inf
    from hysteresis_ftc.studies import controller_comparison

    result = controller_comparison.run(
        n_points=20001, engine="serial", progress=False,
        parameters={"controller": ["prescribed_performance"],
                    "failures": ["intermittent", "sequential"],
                    "actuators": ["bouc_wen", "backlash_like"]})
    t = result.table
    assert list(t["status"]) == ["ok"] * 4
    np.testing.assert_allclose(t["funnel_margin"], 0.7, atol=1e-9)
    assert (t["max_abs_e_final"] < RHO_INF).all()
