"""The second worked system: its zero dynamics pass, and its loop tracks."""

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import simulate
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.systems import zero_dynamics_example as example


def test_declaration_has_zero_dynamics_beyond_the_relative_degree():
    model = example.model()
    assert (model.rho, model.nz, model.n, model.q, model.m) == (2, 1, 3, 2, 2)
    f, xi, x, a = model.zero_dynamics()
    x1, x2 = x
    assert sp.expand(f[0] - (-xi[0] - a[1] * xi[0]**3 + x1 * x2)) == 0


def test_zero_dynamics_pass_the_sos_certificate():
    report = example.check()
    assert report.verdict == "ISS"
    sos = report.layer("sos")
    assert (sos.result, sos.kind, sos.degree) == ("ISS", "verified certificate", 2)
    assert report.guarantee.startswith(
        "ISS for every parameter in the box, by a verified certificate")
    assert report.layer("lmi").kind == "verified certificate"


@pytest.fixture(scope="module")
def response():
    loop = example.closed_loop_example()
    return simulate(loop, 3.0, n_points=301)


def test_closed_loop_tracks_through_the_stuck_actuator(response):
    t = response.time
    e = np.asarray(response.outputs["e"])
    assert response.success
    assert np.max(np.abs(e[t > 1.0])) < 0.03
    # actuator 2 is stuck at 0.5 from t = 1.5 s (rho = 0, u = u_k)
    u2 = np.asarray(response.outputs["u[1]"])
    assert np.allclose(u2[t > 1.5], 0.5, rtol=0, atol=1e-12)
    assert np.max(np.abs(e[t > 2.0])) < 0.03


def test_zero_dynamics_obey_their_iss_estimate_along_the_loop(response):
    # V = xi^2: V' = -2 xi^2 - 2 a2 xi^4 + 2 xi x1 x2 <= -V + (x1 x2)^2, so
    # V(t) <= exp(-t) V(0) + sup_{s <= t} (x1 x2)^2, independently of the loop.
    t = response.time
    xi = np.asarray(response.outputs["xi[0]"])
    w2 = (np.asarray(response.outputs["x[0]"]) * np.asarray(response.outputs["x[1]"]))**2
    bound = np.exp(-t) * xi[0]**2 + np.maximum.accumulate(w2)
    assert np.all(xi**2 <= bound * (1 + 1e-5) + 1e-8)


def test_failures_can_be_replaced():
    loop = example.closed_loop_example(failures=[None, Stuck(at=0.5, value=0.0)])
    assert loop.name == "zero_dynamics_example"
