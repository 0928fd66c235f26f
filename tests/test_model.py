"""StrictFeedbackModel: the declaration of the plant class (1) and its checks."""

import itertools
import re

import pytest
import sympy as sp

from hysteresis_ftc import StrictFeedbackModel

x1, x2, x3, x4 = X = sp.symbols("x1:5")
z1, z2 = sp.symbols("z1 z2")
t = sp.Symbol("t")


def paper_kwargs(**overrides):
    kw = dict(x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
              beta=[sp.Float(1.9) + sp.Float(0.1) * sp.sin(x1), sp.exp(x1)],
              b_sign=[1, 1], delta=sp.Float(0.4) * x1**2)
    kw.update(overrides)
    return kw


def test_paper_model_attributes():
    model = StrictFeedbackModel(**paper_kwargs())
    assert (model.rho, model.q, model.m, model.nz, model.n) == (2, 1, 2, 0, 2)
    assert model.x == (x1, x2)
    assert model.phi.shape == (2, 1)
    assert sp.simplify(model.phi[0, 0] - (1 + x1**2)) == 0
    assert sp.simplify(model.phi[1, 0] - (1 + sp.sin(x1))) == 0
    assert model.b_sign == (1, 1)
    assert len(model.beta) == 2
    assert model.phi0 == 0
    assert model.delta == sp.Float(0.4) * x1**2
    assert len(model.a_symbols) == 1
    assert model.psi.shape == (0, 1)
    assert model.t == sp.Symbol("t")
    assert "rho=2" in repr(model) and "m=2" in repr(model)


# --------------------------------------------------------------------------
# Accepted models: rho = 1, 2, 3; q = 1, 2; m = 1, 3.
# --------------------------------------------------------------------------

def chain_phi(rho, q):
    """Row i depends on x_1 .. x_(i+1) only (the strict-feedback structure)."""
    rows = []
    for i in range(rho):
        xi_ = X[i]
        row = [xi_ ** (j + 1) + X[0] * sp.sin(xi_) ** j for j in range(q)]
        rows.append(row if q > 1 else row[0])
    return rows


@pytest.mark.parametrize("rho, q, m", list(itertools.product([1, 2, 3], [1, 2], [1, 3])))
def test_accepted_shapes(rho, q, m):
    xs = list(X[:rho])
    beta = [2 + sp.cos(xs[0]) * k / 2 for k in range(m)]
    signs = [(-1) ** k for k in range(m)]
    model = StrictFeedbackModel(x=xs, phi=chain_phi(rho, q), beta=beta,
                                b_sign=signs, delta=xs[-1] ** 2 * (1 + sp.sin(t)) ** 2,
                                phi0=xs[0] * xs[-1], t=t)
    assert (model.rho, model.q, model.m, model.nz, model.n) == (rho, q, m, 0, rho)
    assert model.phi.shape == (rho, q)
    assert len(model.beta) == m
    assert model.b_sign == tuple(signs)
    assert len(model.a_symbols) == q
    f, xi, x, a = model.zero_dynamics()
    assert f.shape == (0, 1) and xi == () and x == tuple(xs) and len(a) == q


@pytest.mark.parametrize("rho, q", [(1, 1), (2, 2), (3, 1)])
def test_accepted_with_zero_dynamics(rho, q):
    xs = list(X[:rho])
    model = StrictFeedbackModel(
        x=xs, phi=chain_phi(rho, q), beta=[1 + xs[0] ** 2], b_sign=[-1],
        xi=[z1, z2], psi=[-z1 + xs[0] ** 2, -2 * z2 + z1 * xs[-1]],
        phi_xi=[[xs[0]] * q, [sp.sin(z1)] + [0] * (q - 1)],
        phi0=z1 * xs[0] - z2)
    assert (model.nz, model.n) == (2, rho + 2)
    assert model.xi == (z1, z2)
    assert model.phi_xi.shape == (2, q)


def test_zero_dynamics_field():
    # xi' = psi + phi_xi a, written out by hand
    model = StrictFeedbackModel(
        x=[x1, x2], phi=[[x1, 0], [x2, x1 * x2]], beta=[1], b_sign=[1],
        xi=[z1, z2], psi=[-z1 + x1**2, -3 * z2 + sp.sin(z1)],
        phi_xi=[[x1, z2], [0, x2 * z1]])
    f, xi, x, a = model.zero_dynamics()
    a1, a2 = a
    assert xi == (z1, z2) and x == (x1, x2) and a == model.a_symbols
    expected = sp.Matrix([-z1 + x1**2 + a1 * x1 + a2 * z2,
                          -3 * z2 + sp.sin(z1) + a2 * x2 * z1])
    assert f.shape == (2, 1)
    assert sp.simplify(f - expected) == sp.zeros(2, 1)


def test_zero_dynamics_without_regressor():
    model = StrictFeedbackModel(x=[x1], phi=[x1], beta=[1], b_sign=[1],
                                xi=[z1], psi=[-z1 + x1])
    f, _, _, _ = model.zero_dynamics()
    assert sp.simplify(f[0] - (-z1 + x1)) == 0
    assert model.phi_xi == sp.zeros(1, 1)


def test_scalar_symbol_and_matrix_inputs_are_accepted():
    model = StrictFeedbackModel(x=x1, phi=sp.Matrix([[x1, x1**2]]), beta=(3,),
                                b_sign=(1,))
    assert (model.rho, model.q, model.m) == (1, 2, 1)


# --------------------------------------------------------------------------
# Rejected declarations: each names the parameter.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("phi, bad", [
    ([x2, x1], "phi[0]"),                      # phi_1 depends on x2
    ([x1 * x2, 0], "phi[0]"),
    ([[x1, sp.sin(x2)], [x1, x2]], "phi[0]"),  # q = 2, second entry
])
def test_phi_depending_on_later_states_rho2(phi, bad):
    with pytest.raises(ValueError, match=re.escape(f"The '{bad}' ") +
                       r"parameter of StrictFeedbackModel must be an expression of x_1 "
                       r"\.\. x_1 \(strict feedback\) only \(it depends on x2\)"):
        StrictFeedbackModel(**paper_kwargs(phi=phi))


def test_phi_depending_on_later_states_rho3():
    with pytest.raises(ValueError, match=r"'phi\[1\]' parameter of "
                       r"StrictFeedbackModel must be an expression of x_1 \.\. x_2.*x3"):
        StrictFeedbackModel(x=[x1, x2, x3], phi=[x1, x1 + x3, x2], beta=[1],
                            b_sign=[1])


@pytest.mark.parametrize("phi", [[x1, t], [x1 + z1, x2]])
def test_phi_depending_on_time_or_zero_dynamics(phi):
    with pytest.raises(ValueError, match=r"'phi\[\d\]' parameter of StrictFeedbackModel"):
        StrictFeedbackModel(**paper_kwargs(phi=phi, xi=[z1], psi=[-z1]))


@pytest.mark.parametrize("kw, exc, name", [
    (dict(x="x1"), TypeError, "x"),
    (dict(x=[1, 2]), TypeError, "x"),
    (dict(x=[x1, "x2"]), TypeError, "x"),
    (dict(x=[]), ValueError, "x"),
    (dict(x=[x1, x1]), ValueError, "x"),
    (dict(phi="1 + x1**2"), TypeError, "phi"),
    (dict(phi=[1 + x1**2]), ValueError, "phi"),                 # rho rows needed
    (dict(phi=[1, 2, 3]), ValueError, "phi"),
    (dict(phi=[[1, x1], [1]]), ValueError, "phi"),              # unequal rows
    (dict(phi=["x1", 1]), TypeError, "phi[0]"),
    (dict(phi=[True, 1]), TypeError, "phi[0]"),
    (dict(beta=sp.exp(x1)), TypeError, "beta"),
    (dict(beta="exp(x1)"), TypeError, "beta"),
    (dict(beta=[]), ValueError, "beta"),
    (dict(beta=[1, "2"]), TypeError, "beta[1]"),
    (dict(beta=[1, 0]), ValueError, "beta[1]"),                 # beta of zero
    (dict(beta=[0.0, 1]), ValueError, "beta[0]"),
    (dict(beta=[x1 - x1, 1]), ValueError, "beta[0]"),
    (dict(beta=[1, t]), ValueError, "beta[1]"),                 # beta(x) only
    (dict(b_sign=[1]), ValueError, "b_sign"),                   # m = 2
    (dict(b_sign=[1, 1, 1]), ValueError, "b_sign"),
    (dict(b_sign=[1, 2]), ValueError, "b_sign"),
    (dict(b_sign=[1, 0]), ValueError, "b_sign"),
    (dict(b_sign=[True, 1]), ValueError, "b_sign"),
    (dict(b_sign="+1"), TypeError, "b_sign"),
    (dict(b_sign=1), TypeError, "b_sign"),
    (dict(delta="x1"), TypeError, "delta"),
    (dict(delta=x1 + z1, xi=[z1], psi=[-z1]), ValueError, "delta"),  # delta(x, t) only
    (dict(phi0=t), ValueError, "phi0"),
    (dict(phi0="x1"), TypeError, "phi0"),
    (dict(xi=[z1], psi=[]), ValueError, "psi"),                 # psi length mismatch
    (dict(xi=[z1], psi=[-z1, z1]), ValueError, "psi"),
    (dict(xi=[z1, z2], psi=[-z1]), ValueError, "psi"),
    (dict(psi=[x1]), ValueError, "psi"),                        # no xi, one psi
    (dict(xi=[z1], psi=-z1), TypeError, "psi"),
    (dict(xi=[z1], psi=[-z1 + t]), ValueError, "psi[0]"),
    (dict(xi=[x1], psi=[-x1]), ValueError, "xi"),               # clash with x
    (dict(xi=[t], psi=[-t]), ValueError, "xi"),                 # clash with t
    (dict(phi_xi=[[x1]]), ValueError, "phi_xi"),                # no xi
    (dict(xi=[z1], psi=[-z1], phi_xi=[[x1], [x2]]), ValueError, "phi_xi"),
    (dict(xi=[z1], psi=[-z1], phi_xi=[[x1, x2]]), ValueError, "phi_xi"),  # q = 1
    (dict(xi=[z1], psi=[-z1], phi_xi=[[t]]), ValueError, "phi_xi[0]"),
    (dict(t="t"), TypeError, "t"),
    (dict(name=""), TypeError, "name"),
    (dict(name=3), TypeError, "name"),
])
def test_bad_declarations_name_the_parameter(kw, exc, name):
    with pytest.raises(exc, match=re.escape(f"The '{name}' parameter of "
                                            "StrictFeedbackModel")):
        StrictFeedbackModel(**paper_kwargs(**kw))


def test_keyword_only():
    with pytest.raises(TypeError, match="positional"):
        StrictFeedbackModel([x1], [x1], [1], [1])


def test_misspelt_keyword_is_rejected():
    with pytest.raises(TypeError, match="bsign"):
        StrictFeedbackModel(x=[x1], phi=[x1], beta=[1], bsign=[1])


@pytest.mark.parametrize("kw, name", [
    (dict(beta=[float("nan"), 1]), "beta[0]"),
    (dict(beta=[1, sp.oo]), "beta[1]"),
    (dict(phi=[float("inf"), 1]), "phi[0]"),
    (dict(phi=[x1, sp.zoo]), "phi[1]"),
    (dict(delta=float("nan")), "delta"),
    (dict(phi0=-sp.oo), "phi0"),
    (dict(xi=[z1], psi=[sp.nan]), "psi[0]"),
])
def test_non_finite_constants_are_rejected(kw, name):
    # A declaration with nan or infinity in it is no plant; it must fail at
    # construction, naming the parameter, not as nan states in a simulation.
    with pytest.raises(ValueError, match=re.escape(f"The '{name}' parameter of "
                                                   "StrictFeedbackModel")):
        StrictFeedbackModel(**paper_kwargs(**kw))
