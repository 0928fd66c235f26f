"""Contract of every block factory, and of every public docstring.

Each factory in :mod:`hysteresis_ftc.blocks` constructs with its defaults,
returns a ``control.NonlinearIOSystem`` whose signals carry the documented
names, takes keyword-only parameters, and rejects bad values with the house
message naming the parameter and the factory (:class:`hysteresis_ftc.errors.ParameterError`).
"""

import functools
import importlib
import inspect
import math
import os
import re
import warnings

import control as ct
import pytest
import sympy as sp
from numpydoc.docscrape import ClassDoc, FunctionDoc

import hysteresis_ftc
from hysteresis_ftc import StrictFeedbackModel, blocks, gains, systems
from hysteresis_ftc.blocks import PartialLoss, Stuck
from hysteresis_ftc.failures import Intermittent

x1, x2, z1 = sp.symbols("x1 x2 z1")
q_sym = sp.Symbol("q")

#: A small model with every dimension distinct: rho = 2, q = 2, m = 2, nz = 1.
#: The reference of the contract's reference block.
SIN_3T = sp.sin(3 * sp.Symbol("t"))

MODEL = StrictFeedbackModel(
    x=[x1, x2], phi=[[x1, 0], [0, x1 * x2]], beta=[1, 2 + sp.sin(x1)],
    b_sign=[1, -1], xi=[z1], psi=[-z1 + x1], phi_xi=[[0, x2]], name="small")
#: The same with unknown control directions (``b_sign=None``).
UNSIGNED = StrictFeedbackModel(
    x=[x1, x2], phi=[[x1, 0], [0, x1 * x2]], beta=[1, 2 + sp.sin(x1)],
    b_sign=None, xi=[z1], psi=[-z1 + x1], phi_xi=[[0, x2]], name="unsigned")


def vec(base, n):
    return [f"{base}[{i}]" for i in range(n)]


# the ports of every controller derived from a design program (MODEL: rho = 2, q = 1, m = 2)
CONTROLLER_INPUTS = (vec("x", 2) + vec("xi", 1) + vec("a_hat", 2) + vec("k_hat", 3)
                     + vec("yr", 4) + vec("x_dot", 2) + vec("xi_dot", 1)
                     + vec("a_hat_dot", 2) + vec("k_hat_dot", 3))
CONTROLLER_OUTPUTS = (vec("uc", 2) + vec("uc_dot", 2) + vec("z", 2) + ["alpha_rho"]
                      + vec("tau", 2) + vec("omega", 3))

# factory name -> (call with keyword overrides, documented inputs, outputs, states)
FACTORIES = {
    "bouc_wen_actuator": (
        lambda **kw: blocks.bouc_wen_actuator(**kw),
        ["uc", "uc_dot"], ["v"], ["zeta"]),
    "backlash_like_actuator": (
        lambda **kw: blocks.backlash_like_actuator(**{
            "alpha": 1.0, "c": 3.1635, "B1": 0.345, **kw}),
        ["uc", "uc_dot"], ["v"], ["v"]),
    "prandtl_ishlinskii_actuator": (
        lambda **kw: blocks.prandtl_ishlinskii_actuator(**{
            "p0": 1.0, "thresholds": [0.0, 1.0, 2.0], "weights": [0.5, 0.3, 0.2], **kw}),
        ["uc", "uc_dot"], ["v"], ["w[0]", "w[1]", "w[2]"]),
    "actuator_lag": (
        lambda **kw: blocks.actuator_lag(**kw),
        ["uc"], ["w", "w_dot"], ["w"]),
    "failure_switch": (
        lambda **kw: blocks.failure_switch(**kw),
        ["v"], ["u"], []),
    "plant": (
        lambda model=MODEL, **kw: blocks.plant(model, **kw),
        vec("u", 2),
        vec("x", 2) + vec("xi", 1) + ["y"] + vec("x_dot", 2) + vec("xi_dot", 1),
        vec("x", 2) + vec("xi", 1)),
    "backstepping_controller": (
        lambda model=MODEL, **kw: blocks.backstepping_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        []),
    "nominal_controller": (
        lambda model=MODEL, **kw: blocks.nominal_controller(model, **kw),
        vec("x", 2) + vec("xi", 1) + vec("yr", 4) + vec("x_dot", 2) + vec("xi_dot", 1),
        vec("uc", 2) + vec("uc_dot", 2) + vec("z", 2) + ["alpha_rho"],
        []),
    "no_high_gain_controller": (
        lambda model=MODEL, **kw: blocks.no_high_gain_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        []),
    "sign_robust_controller": (
        lambda model=MODEL, **kw: blocks.sign_robust_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        []),
    "dynamic_surface_controller": (
        lambda model=MODEL, **kw: blocks.dynamic_surface_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        ["s[0]"]),
    "command_filtered_controller": (
        lambda model=MODEL, **kw: blocks.command_filtered_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        ["x_c[0]", "x_c_dot[0]", "xi_c[0]"]),
    "prescribed_performance_controller": (
        lambda model=MODEL, **kw: blocks.prescribed_performance_controller(model, **{
            "rho0": 1.0, "rho_inf": 0.01, "l": 1.0, **kw}),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS + ["funnel"],
        []),
    "nussbaum_controller": (
        lambda model=MODEL, **kw: blocks.nussbaum_controller(model, **kw),
        CONTROLLER_INPUTS,
        CONTROLLER_OUTPUTS,
        []),
    "adaptive_laws": (
        lambda model=MODEL, **kw: blocks.adaptive_laws(model, **kw),
        vec("tau", 2) + vec("omega", 3) + ["z_rho"],
        vec("a_hat", 2) + vec("k_hat", 3) + vec("a_hat_dot", 2) + vec("k_hat_dot", 3),
        vec("a_hat", 2) + vec("k_hat", 3)),
    "reference": (
        lambda expr=SIN_3T, **kw: blocks.reference(expr, **kw),
        [], vec("yr", 4), []),
    "equations_block": (
        lambda **kw: blocks.equations_block(**{
            "name": "equations", "states": [x1], "inputs": [x2],
            "update": [-x1 + q_sym * x2], "outputs": {"y": x1},
            "params": {q_sym: 2.0}, **kw}),
        ["x2"], ["y"], ["x1"]),
    "fmu_block": (
        lambda **kw: blocks.fmu_block(_plant_fmu(), **kw),
        vec("u", 2),
        vec("x", 2) + vec("xi", 1) + ["y"] + vec("x_dot", 2) + vec("xi_dot", 1),
        vec("x", 2) + vec("xi", 1)),
}


@functools.cache
def _plant_fmu():
    """The contract's plant exported as an FMU, once (fmpy and a C compiler)."""
    import tempfile

    from _c_tools import need
    from _required import missing

    try:
        import fmpy  # noqa: F401
    except ImportError:
        missing("fmpy is not installed (the fmi extra)")
    need("cc")
    from hysteresis_ftc.fmi import export_fmu

    path = os.path.join(tempfile.mkdtemp(prefix="contract_"), "plant.fmu")
    return export_fmu(blocks.plant(MODEL), path).path


def _found_entries():
    """Entries for the models and controllers found in their folders that the
    table above does not list: a new module is in the contract tests by being
    there. Their ports are checked against the folder's contract instead of
    a documented list."""
    out = {}
    for registry, examples, kind in (
            (blocks.ACTUATOR_MODELS, blocks.actuators.EXAMPLES, "actuator"),
            (blocks.CONTROLLERS, blocks.controllers.EXAMPLES, "controller")):
        for name, fn in registry.items():
            if fn.__name__ in FACTORIES:
                continue
            example = examples[name]
            if kind == "actuator":
                def make(fn=fn, example=example, **kw):
                    return fn(**{**example, **kw})
            else:
                def make(model=MODEL, fn=fn, example=example, **kw):
                    return fn(model, **{**example, **kw})
            out[fn.__name__] = (make, kind, None, None)
    return out


FACTORIES.update(_found_entries())


def _declared_bad_values():
    """Bad values of every declared parameter of the found factories, from the
    declarations themselves: a string (the wrong kind), and for a bounded real
    parameter a value beyond its bound."""
    out = []
    for fn in (*blocks.ACTUATOR_MODELS.values(), *blocks.CONTROLLERS.values()):
        for p in getattr(fn, "declared_params", ()):
            if p.initial and p.kind != "real":
                continue
            out.append((fn.__name__, {p.name: "1"}, TypeError, p.name))
            if p.kind == "real" and p.low is not None:
                out.append((fn.__name__, {p.name: p.low - 1.0}, ValueError, p.name))
            if p.kind == "real" and p.high is not None:
                out.append((fn.__name__, {p.name: p.high + 1.0}, ValueError, p.name))
    return out


def test_every_factory_is_covered():
    # the analysis functions beside the factories (describing functions) make no block
    factories = {name for name in blocks.__all__
                 if inspect.isfunction(getattr(blocks, name))
                 and getattr(blocks, name).__module__ != blocks.describing.__name__}
    assert factories == set(FACTORIES)


@pytest.mark.parametrize("factory", sorted(FACTORIES))
def test_constructs_with_defaults_and_named_signals(factory):
    make, inputs, outputs, states = FACTORIES[factory]
    sys = make()
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert sys.isctime()
    if inputs == "actuator":  # found in blocks/actuators: the folder's ports
        assert "uc" in sys.input_labels and set(sys.input_labels) <= {"uc", "uc_dot"}
        assert "v" in sys.output_labels
        return
    if inputs == "controller":  # found in blocks/controllers
        assert {f"uc[{j}]" for j in range(MODEL.m)} <= set(sys.output_labels)
        return
    assert sys.input_labels == inputs
    assert sys.output_labels == outputs
    assert sys.state_labels == states
    assert sys.isctime()


@pytest.mark.parametrize("factory", sorted(FACTORIES))
def test_name_is_used(factory):
    sys = FACTORIES[factory][0](name="my_block")
    assert sys.name == "my_block"


@pytest.mark.parametrize("factory", sorted(FACTORIES))
def test_parameters_are_keyword_only(factory):
    sig = inspect.signature(getattr(blocks, factory))
    positional = [p.name for p in sig.parameters.values()
                  if p.kind is not inspect.Parameter.KEYWORD_ONLY]
    assert positional in ([], ["model"], ["expr"], ["path"])
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD
                   for p in sig.parameters.values())


@pytest.mark.parametrize("factory", sorted(FACTORIES))
def test_misspelt_keyword_is_rejected(factory):
    with pytest.raises(TypeError, match="unexpected keyword argument 'nmae'"):
        FACTORIES[factory][0](nmae="x")


BAD = [
    # factory, keywords, exception, parameter
    ("bouc_wen_actuator", dict(mu1="1"), TypeError, "mu1"),
    ("bouc_wen_actuator", dict(mu1=math.nan), ValueError, "mu1"),
    ("bouc_wen_actuator", dict(mu1=0.0), ValueError, "mu1"),
    ("bouc_wen_actuator", dict(mu2=-0.1), ValueError, "mu2"),
    ("bouc_wen_actuator", dict(mu2=math.inf), ValueError, "mu2"),
    ("bouc_wen_actuator", dict(chi1=-1.0), ValueError, "chi1"),
    ("bouc_wen_actuator", dict(chi1=0), ValueError, "chi1"),
    ("bouc_wen_actuator", dict(chi1=None), TypeError, "chi1"),
    ("bouc_wen_actuator", dict(chi1=True), TypeError, "chi1"),
    ("bouc_wen_actuator", dict(chi2=1.5), ValueError, "chi2"),
    ("bouc_wen_actuator", dict(chi1=0.5, chi2=-0.6), ValueError, "chi2"),
    ("bouc_wen_actuator", dict(chi2=math.nan), ValueError, "chi2"),
    ("bouc_wen_actuator", dict(L=0.5), ValueError, "L"),
    ("bouc_wen_actuator", dict(L="2"), TypeError, "L"),
    ("bouc_wen_actuator", dict(zeta0=math.inf), ValueError, "zeta0"),
    ("bouc_wen_actuator", dict(zeta0=[0.0]), TypeError, "zeta0"),
    ("actuator_lag", dict(tau=0.0), ValueError, "tau"),
    ("actuator_lag", dict(tau=-1.0), ValueError, "tau"),
    ("actuator_lag", dict(tau=math.nan), ValueError, "tau"),
    ("actuator_lag", dict(tau="0.1"), TypeError, "tau"),
    ("actuator_lag", dict(w0=math.inf), ValueError, "w0"),
    ("actuator_lag", dict(w0="0"), TypeError, "w0"),
    ("failure_switch", dict(failure="stuck"), TypeError, "failure"),
    ("failure_switch", dict(failure=0.5), TypeError, "failure"),
    ("failure_switch", dict(failure=[Stuck(at=2.0), PartialLoss(at=1.0, rho=0.5)]),
     ValueError, "failure"),                                   # not sorted by at
    ("failure_switch", dict(failure=[Intermittent(Stuck(at=1.0), until=3.0),
                                     PartialLoss(at=2.0, rho=0.5)]),
     ValueError, "failure"),                                   # overlapping
    ("failure_switch", dict(failure=[Stuck(at=1.0), None]), TypeError, "failure"),
    ("fmu_block", dict(parameters={"plant.q": 1.0}), ValueError, "parameters"),
    ("fmu_block", dict(parameters=[1.0]), TypeError, "parameters"),
    ("fmu_block", dict(x0=[0.0]), ValueError, "x0"),
    ("plant", dict(model="paper"), TypeError, "model"),
    ("plant", dict(a=[1.0]), ValueError, "a"),                 # q = 2
    ("plant", dict(a=[1.0, 2.0, 3.0]), ValueError, "a"),
    ("plant", dict(a=[1.0, math.nan]), ValueError, "a"),
    ("plant", dict(a="12"), TypeError, "a"),
    ("plant", dict(a=1.0), TypeError, "a"),
    ("plant", dict(b=[1.0, 1.0]), ValueError, "b"),            # sign of b_2 is -1
    ("plant", dict(b=[0.0, -1.0]), ValueError, "b"),
    ("plant", dict(b=[1.0]), ValueError, "b"),
    ("plant", dict(b=[1.0, -math.inf]), ValueError, "b"),
    ("plant", dict(x0=[0.0]), ValueError, "x0"),
    ("plant", dict(x0=[0.0, math.nan]), ValueError, "x0"),
    ("plant", dict(xi0=[0.0, 0.0]), ValueError, "xi0"),        # nz = 1
    ("plant", dict(eta="x1"), TypeError, "eta"),
    ("plant", dict(eta=x1 * q_sym), ValueError, "eta"),
    ("plant", dict(d=x1), ValueError, "d"),                    # d(t) only
    ("plant", dict(d=math.nan), ValueError, "d"),
    ("backstepping_controller", dict(model=None), TypeError, "model"),
    ("backstepping_controller", dict(c=[1.0]), ValueError, "c"),   # rho = 2
    ("backstepping_controller", dict(c=[1.0, 0.0]), ValueError, "c"),
    ("backstepping_controller", dict(c=[1.0, math.nan]), ValueError, "c"),
    ("backstepping_controller", dict(c="11"), TypeError, "c"),
    ("backstepping_controller", dict(Gamma=-1.0), ValueError, "Gamma"),
    ("backstepping_controller", dict(Gamma=math.inf), ValueError, "Gamma"),
    ("backstepping_controller", dict(Gamma=[1.0, 2.0, 3.0]), ValueError, "Gamma"),
    ("backstepping_controller", dict(Gamma="1"), TypeError, "Gamma"),
    ("backstepping_controller", dict(Gamma=[[1.0, 0.5], [0.0, 1.0]]), ValueError,
     "Gamma"),
    ("backstepping_controller", dict(gain="fast"), ValueError, "gain"),
    ("backstepping_controller", dict(gain=3.0), TypeError, "gain"),
    ("adaptive_laws", dict(model=3), TypeError, "model"),
    ("adaptive_laws", dict(Gamma=[[1.0, 2.0], [2.0, 1.0]]), ValueError, "Gamma"),
    ("adaptive_laws", dict(Gamma_k=[1.0, 1.0]), ValueError, "Gamma_k"),  # m + 1 = 3
    ("adaptive_laws", dict(Gamma_k=math.nan), ValueError, "Gamma_k"),
    ("adaptive_laws", dict(Gamma_k="x"), TypeError, "Gamma_k"),
    ("adaptive_laws", dict(a_hat0=[1.0]), ValueError, "a_hat0"),
    ("adaptive_laws", dict(a_hat0=[math.inf, 0.0]), ValueError, "a_hat0"),
    ("adaptive_laws", dict(k_hat0=[1.0, 0.0]), ValueError, "k_hat0"),
    ("adaptive_laws", dict(k_hat0="abc"), TypeError, "k_hat0"),
    ("reference", dict(expr="sin(t)"), TypeError, "expr"),
    ("reference", dict(expr=x1), ValueError, "expr"),
    ("reference", dict(expr=math.nan), ValueError, "expr"),
    ("reference", dict(order=-1), ValueError, "order"),
    ("reference", dict(order=1.5), TypeError, "order"),
    ("reference", dict(t="t"), TypeError, "t"),
    ("backlash_like_actuator", dict(alpha=0.0), ValueError, "alpha"),
    ("backlash_like_actuator", dict(alpha="1"), TypeError, "alpha"),
    ("backlash_like_actuator", dict(c=-1.0), ValueError, "c"),
    ("backlash_like_actuator", dict(B1=3.1635), ValueError, "B1"),  # c <= B1
    ("backlash_like_actuator", dict(B1=5.0), ValueError, "B1"),
    ("backlash_like_actuator", dict(v0=math.nan), ValueError, "v0"),
    ("prandtl_ishlinskii_actuator", dict(p0=0.0), ValueError, "p0"),
    ("prandtl_ishlinskii_actuator", dict(thresholds=[1.0, 0.5, 2.0]), ValueError,
     "thresholds"),                                                 # unsorted
    ("prandtl_ishlinskii_actuator", dict(thresholds=[-1.0, 0.5, 2.0]), ValueError,
     "thresholds"),                                                 # negative
    ("prandtl_ishlinskii_actuator", dict(thresholds=[0.0, 1.0, 1.0]), ValueError,
     "thresholds"),                                                 # repeated
    ("prandtl_ishlinskii_actuator", dict(thresholds=[]), ValueError, "thresholds"),
    ("prandtl_ishlinskii_actuator", dict(thresholds="01"), TypeError, "thresholds"),
    ("prandtl_ishlinskii_actuator", dict(weights=[0.5, 0.0, 0.2]), ValueError,
     "weights"),                                                    # not positive
    ("prandtl_ishlinskii_actuator", dict(weights=[0.5, -0.3, 0.2]), ValueError,
     "weights"),
    ("prandtl_ishlinskii_actuator", dict(weights=[0.5, 0.3]), ValueError, "weights"),
    ("prandtl_ishlinskii_actuator", dict(w0=[0.0, math.inf, 0.0]), ValueError, "w0"),
    ("nominal_controller", dict(model="paper"), TypeError, "model"),
    ("nominal_controller", dict(c=[1.0, -1.0]), ValueError, "c"),
    ("nominal_controller", dict(a_hat0=[0.0]), ValueError, "a_hat0"),     # q = 2
    ("nominal_controller", dict(a_hat0=[0.0, math.nan]), ValueError, "a_hat0"),
    ("nominal_controller", dict(k_hat0=[1.0, 0.0]), ValueError, "k_hat0"),  # m + 1 = 3
    ("nominal_controller", dict(k_hat0="abc"), TypeError, "k_hat0"),
    ("nominal_controller", dict(gain="fast"), ValueError, "gain"),
    ("no_high_gain_controller", dict(model=1), TypeError, "model"),
    ("no_high_gain_controller", dict(c=[1.0]), ValueError, "c"),
    ("no_high_gain_controller", dict(Gamma=-1.0), ValueError, "Gamma"),
    ("no_high_gain_controller", dict(jacobian="exact"), ValueError, "jacobian"),
    ("sign_robust_controller", dict(model=None), TypeError, "model"),
    ("sign_robust_controller", dict(c=[0.0, 1.0]), ValueError, "c"),
    ("sign_robust_controller", dict(Gamma=math.nan), ValueError, "Gamma"),
    ("sign_robust_controller", dict(K0=-1.0), ValueError, "K0"),
    ("sign_robust_controller", dict(K0="1"), TypeError, "K0"),
    ("sign_robust_controller", dict(hysteresis_bound=-0.5), ValueError,
     "hysteresis_bound"),
    ("sign_robust_controller", dict(hysteresis_bound=math.inf), ValueError,
     "hysteresis_bound"),
    ("sign_robust_controller", dict(boundary_layer=0.0), ValueError, "boundary_layer"),
    ("sign_robust_controller", dict(boundary_layer=-0.1), ValueError, "boundary_layer"),
    ("sign_robust_controller", dict(boundary_layer="0.1"), TypeError, "boundary_layer"),
    ("dynamic_surface_controller", dict(model="paper"), TypeError, "model"),
    ("dynamic_surface_controller", dict(c=[1.0, -1.0]), ValueError, "c"),
    ("dynamic_surface_controller", dict(Gamma=0.0), ValueError, "Gamma"),
    ("dynamic_surface_controller", dict(tau=0.0), ValueError, "tau"),
    ("dynamic_surface_controller", dict(tau=-0.01), ValueError, "tau"),
    ("dynamic_surface_controller", dict(tau=math.inf), ValueError, "tau"),
    ("dynamic_surface_controller", dict(tau=[0.01, 0.01]), ValueError, "tau"),  # rho - 1 = 1
    ("dynamic_surface_controller", dict(tau="0.01"), TypeError, "tau"),
    ("dynamic_surface_controller", dict(gain="fast"), ValueError, "gain"),
    ("dynamic_surface_controller", dict(jacobian="exact"), ValueError, "jacobian"),
    ("command_filtered_controller", dict(model=None), TypeError, "model"),
    ("command_filtered_controller", dict(c=[1.0]), ValueError, "c"),
    ("command_filtered_controller", dict(omega=0.0), ValueError, "omega"),
    ("command_filtered_controller", dict(omega=-100.0), ValueError, "omega"),
    ("command_filtered_controller", dict(omega=math.nan), ValueError, "omega"),
    ("command_filtered_controller", dict(omega=[100.0, 100.0]), ValueError, "omega"),
    ("command_filtered_controller", dict(zeta=0.0), ValueError, "zeta"),
    ("command_filtered_controller", dict(zeta=-1.0), ValueError, "zeta"),
    ("command_filtered_controller", dict(zeta=None), TypeError, "zeta"),
    ("prescribed_performance_controller", dict(model=1.0), TypeError, "model"),
    ("prescribed_performance_controller", dict(rho0=0.0), ValueError, "rho0"),
    ("prescribed_performance_controller", dict(rho0=-1.0), ValueError, "rho0"),
    ("prescribed_performance_controller", dict(rho0=0.005), ValueError, "rho0"),  # < rho_inf
    ("prescribed_performance_controller", dict(rho0="1"), TypeError, "rho0"),
    ("prescribed_performance_controller", dict(rho_inf=0.0), ValueError, "rho_inf"),
    ("prescribed_performance_controller", dict(rho_inf=math.inf), ValueError, "rho_inf"),
    ("prescribed_performance_controller", dict(l=-1.0), ValueError, "l"),
    ("prescribed_performance_controller", dict(l=math.nan), ValueError, "l"),
    ("prescribed_performance_controller", dict(Gamma=-1.0), ValueError, "Gamma"),
    ("nussbaum_controller", dict(model="paper"), TypeError, "model"),
    ("nussbaum_controller", dict(c=[1.0, 0.0]), ValueError, "c"),
    ("nussbaum_controller", dict(Gamma=[1.0, -1.0]), ValueError, "Gamma"),
    ("nussbaum_controller", dict(gain=2.0), TypeError, "gain"),
] + [(factory, dict(name=3), TypeError, "name") for factory in sorted(FACTORIES)] + [
    # unknown control directions: every controller that multiplies by sign(b_j)
    (factory, dict(model=UNSIGNED), ValueError, "model")
    for factory in sorted(FACTORIES) if factory.endswith("_controller")
    and factory != "nussbaum_controller"] + _declared_bad_values()


@pytest.mark.parametrize(
    "factory, kw, exc, param", BAD,
    ids=[f"{f}-{p}-{i}" for i, (f, _, _, p) in enumerate(BAD)])
def test_rejects_bad_value_naming_the_parameter(factory, kw, exc, param):
    with pytest.raises(exc, match=re.escape(f"The '{param}' parameter of {factory}")):
        FACTORIES[factory][0](**kw)


def test_the_nussbaum_controller_takes_unknown_control_directions():
    ctrl = blocks.nussbaum_controller(UNSIGNED)
    assert ctrl.output_labels == FACTORIES["nussbaum_controller"][2]


def test_unknown_directions_are_refused_naming_the_controller_that_takes_them():
    with pytest.raises(ValueError, match=re.escape(
            "The 'model' parameter of dynamic_surface_controller must be a "
            "StrictFeedbackModel with known control directions (b_sign): its law "
            "multiplies by sign(b_j), and this model declares them unknown "
            "(b_sign=None); nussbaum_controller does not need them.")):
        blocks.dynamic_surface_controller(UNSIGNED)


def test_message_shape():
    # the house message: domain and value received, in one sentence shape
    with pytest.raises(ValueError, match=re.escape(
            "The 'chi1' parameter of bouc_wen_actuator must be a finite float "
            "> 0.0. Got -1.0 instead.")):
        blocks.bouc_wen_actuator(chi1=-1.0)


# --------------------------------------------------------------------------
# Meta-test: every public name has a numpydoc docstring.
# --------------------------------------------------------------------------

NAMESPACES = [hysteresis_ftc, blocks, gains, systems]


def public_objects():
    for mod in NAMESPACES:
        for name in mod.__all__:
            yield f"{mod.__name__}.{name}", getattr(mod, name)


PUBLIC = dict(public_objects())


def documented_names(doc):
    names = set()
    for p in doc["Parameters"]:
        names.update(n.strip().lstrip("*") for n in p.name.split(","))
    return names


# data (a constant) is documented by its #: comment, which the docs build renders
@pytest.mark.parametrize("path", sorted(p for p, o in PUBLIC.items()
                                        if callable(o) or inspect.ismodule(o)))
def test_public_name_has_numpydoc_docstring(path):
    obj = PUBLIC[path]
    assert inspect.getdoc(obj), f"{path} has no docstring"
    if inspect.ismodule(obj):
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # numpydoc warns on malformed sections
        doc = ClassDoc(obj) if inspect.isclass(obj) else FunctionDoc(obj)
    assert "".join(doc["Summary"]).strip(), f"{path} has no summary line"
    if inspect.isfunction(obj):
        assert doc["Parameters"] or doc["Returns"], \
            f"{path} has neither a Parameters nor a Returns section"


@pytest.mark.parametrize("path", sorted(p for p, o in PUBLIC.items()
                                        if inspect.isfunction(o)))
def test_function_documents_every_parameter(path):
    obj = PUBLIC[path]
    doc = FunctionDoc(obj)
    params = [p.name for p in inspect.signature(obj).parameters.values()
              if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    missing = [p for p in params if p not in documented_names(doc)]
    assert not missing, f"{path} does not document {missing}"


def test_all_names_exist():
    for mod in NAMESPACES + [importlib.import_module("hysteresis_ftc.failures")]:
        for name in mod.__all__:
            assert hasattr(mod, name), f"{mod.__name__}.__all__ lists {name!r}"
