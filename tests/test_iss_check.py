"""check_iss, quick_check and the warning: verdicts, guarantees, bad input."""

import dataclasses
import inspect
import warnings

import pytest
import sympy as sp
from numpydoc.docscrape import ClassDoc, FunctionDoc

from hysteresis_ftc import StrictFeedbackModel, iss
from hysteresis_ftc.iss import (
    ISSReport,
    ISSWarning,
    check_iss,
    check_zero_dynamics,
    quick_check,
    warn_unless_iss,
)

xi, x, y1, y2, u, a, b = sp.symbols("xi x y1 y2 u a b")
x1, x2 = sp.symbols("x1 x2")


def _model(psi, phi_xi=None):
    return StrictFeedbackModel(x=[x1, x2], phi=[[x1, 0], [0, 0]], beta=[1],
                               b_sign=[1], xi=[xi], psi=psi, phi_xi=phi_xi)


# --- validation ------------------------------------------------------------

@pytest.mark.parametrize("args, kwargs, exc, match", [
    (([-xi, x], [xi], [x]), {}, ValueError,
     r"'f' parameter of check_iss must be a vector field of len\(xi\) = 1 "
     r"entries \(got 2\)"),
    ((sp.Matrix([[-y1, 0], [0, -y2]]), [y1, y2], [u]), {}, ValueError,
     r"'f' parameter of check_iss must be a vector field .* not a 2x2 matrix"),
    (("-xi", [xi], [x]), {}, TypeError, r"'f' parameter of check_iss"),
    ((-xi + b * x, [xi], [x]), {}, ValueError,
     r"'f' parameter of check_iss must be a field of xi, x and a only; it uses b"),
    ((-xi + a * x, [xi], [x], [a]), {}, ValueError,
     r"'a_box' parameter of check_iss must be a box .* \(a\)"),
    ((-xi + a * x, [xi], [x], [a], [(1.0, 0.0)]), {}, ValueError,
     r"'a_box' parameter of check_iss must be \(low, high\) pairs with low <= high; "
     r"for a low = 1.0 > high = 0.0"),
    ((-xi + a * x, [xi], [x], [a], [(0.0, float("nan"))]), {}, ValueError,
     r"'a_box' parameter of check_iss must be \(low, high\) pairs of finite floats"),
    ((-xi + a * x, [xi], [x], [a], [(0.0, 1.0), (0.0, 1.0)]), {}, ValueError,
     r"'a_box' parameter of check_iss must be a sequence of len\(a\) = 1"),
    ((-xi + x, [xi], [x]), {"equilibrium": [1.0]}, ValueError,
     r"'equilibrium' parameter of check_iss must be a point with f\(xi\*, 0, a\) "
     r"= 0 .* residual there is \[-1\]"),
    ((-xi + x + a, [xi], [x], [a], [(0.0, 1.0)]), {}, ValueError,
     r"'equilibrium' parameter of check_iss"),
    ((-xi + x, [xi], [x]), {"equilibrium": [0.0, 0.0]}, ValueError,
     r"'equilibrium' parameter of check_iss must be a sequence of len\(xi\) = 1"),
    ((-xi + x, ["xi"], [x]), {}, TypeError, r"'xi' parameter of check_iss"),
    ((-xi + x, [xi], [xi]), {}, ValueError,
     r"'x' parameter of check_iss must be symbols distinct from xi"),
    ((-xi + x, [xi], [x]), {"layers": ["sos", "magic"]}, ValueError,
     r"'layers' parameter of check_iss"),
    ((-xi + x, [xi], [x]), {"degrees": (2, 3)}, ValueError,
     r"'degrees' parameter of check_iss"),
])
def test_bad_input_is_rejected_naming_the_parameter(args, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        check_iss(*args, **kwargs)


def test_model_without_zero_dynamics_is_rejected():
    model = StrictFeedbackModel(x=[x1], phi=[x1], beta=[1], b_sign=[1])
    with pytest.raises(ValueError, match="'model' parameter of check_zero_dynamics "
                                         "must be a model with zero dynamics"):
        check_zero_dynamics(model)
    with pytest.raises(TypeError, match="'model' parameter of quick_check"):
        quick_check("model")


def test_box_as_dict_and_degenerate_pairs():
    f = -xi - a * xi**3 + x
    r1 = check_iss(f, [xi], [x], [a, b], {"a": (1.0, 2.0)}, layers=["linearization"])
    r2 = check_iss(f, [xi], [x], [a], [(1.5, 1.5)], layers=["linearization"])
    assert r1.layer("linearization").result == "locally ISS"
    assert r2.layer("linearization").covers_box


# --- verdicts ---------------------------------------------------------------

def test_report_is_frozen_and_printable():
    report = check_iss(-2 * xi + x, [xi], [x])
    with pytest.raises(dataclasses.FrozenInstanceError, match="verdict"):
        report.verdict = "not ISS"
    with pytest.raises(dataclasses.FrozenInstanceError, match="result"):
        report.layers[0].result = "ISS"
    text = str(report)
    assert text.startswith("verdict: ISS\nguarantee: ISS, proved")
    assert report.wall_time >= sum(ev.wall_time for ev in report.layers)


def test_explicit_layers_run_in_order_without_stopping():
    report = check_iss(-2 * xi + x, [xi], [x], layers=["falsification", "linearization"])
    assert [ev.layer for ev in report.layers] == ["linearization", "falsification"]
    assert report.verdict == "ISS"


def test_two_dimensional_uncertain_field_is_iss_over_the_box():
    f = [-y1 + a * y2, -a * y1 - y2 - y2**3 + u]
    report = check_iss(f, [y1, y2], [u], [a], [(-2.0, 2.0)])
    assert report.verdict == "ISS"
    assert report.guarantee.startswith(
        "ISS for every parameter in the box, by a verified certificate")
    assert report.layer("linearization").kind == "evidence"
    assert report.layer("lmi").result == "locally ISS"


def test_only_locally_iss():
    # atan saturates at pi/2: locally ISS, not ISS for inputs above pi/2;
    # falsification with |x| <= 1 cannot tell.
    report = check_iss(-sp.atan(xi) + x, [xi], [x])
    assert report.verdict == "locally ISS"
    assert report.guarantee.startswith("Locally ISS, proved (region)")
    assert "for |e(0)|_d <= 1 and sup|x| <= 0.5" in report.guarantee
    assert report.guarantee.endswith("global ISS is neither established nor refuted.")
    assert report.layer("falsification").result == "inconclusive"


def test_inconclusive_when_nothing_decides():
    report = check_iss(-xi**3 + x, [xi], [x], layers=["linearization"])
    assert report.verdict == "inconclusive"
    assert report.locally_iss is None
    assert report.guarantee.startswith("Inconclusive: no layer established or "
                                       "refuted ISS (linearization: inconclusive)")


# --- the cheap check and the warning ---------------------------------------

def test_quick_check_runs_the_cheap_layers():
    model = _model([-xi + x1 * x2], [[-xi**3, 0]])
    report = quick_check(model, a_box=[(0.0, 1.0), (0.0, 0.0)])
    assert [ev.layer for ev in report.layers] == ["linearization", "lmi", "region"]
    assert report.verdict == "locally ISS"
    assert report.wall_time < 10


def test_quick_check_proves_a_globally_contracting_field_without_warning():
    model = _model([-2 * xi + sp.sin(xi) + sp.tanh(x1)])
    report = quick_check(model)
    assert report.verdict == "ISS"
    assert report.guarantee.startswith("ISS, proved (region)")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not warn_unless_iss(report)


def test_warning_names_the_verdict():
    model = _model([-xi**3 + x1])
    report = quick_check(model)
    assert report.verdict == "inconclusive"
    with pytest.warns(ISSWarning, match=r"verdict: 'inconclusive'.*Assumption 4"):
        assert warn_unless_iss(report)
    full = check_zero_dynamics(model)
    assert full.verdict == "ISS"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not warn_unless_iss(full)


def test_unstable_zero_dynamics_are_not_iss_with_a_point_box():
    model = _model([-xi + x1], [[xi, 0]])   # xi' = (a1 - 1) xi + x1, linear
    assert quick_check(model, a_box=[(0.5, 0.5), (0, 0)]).verdict == "ISS"
    report = quick_check(model, a_box=[(2.0, 2.0), (0, 0)])
    assert report.verdict == "not ISS"
    with pytest.warns(ISSWarning, match="verdict: 'not ISS'"):
        warn_unless_iss(report, name="the zero dynamics of 'model'")


def test_auto_equilibrium_of_zero_dynamics_with_an_offset():
    # xi' = -xi + x1 + a1 / 5 with a1 = -0.7: the equilibrium is exactly
    # -7/50, and shifted there the field is -e + x1, linear and contracting.
    model = _model([-xi + x1], [[sp.Rational(1, 5), 0]])
    report = quick_check(model, a_box=[(-0.7, -0.7), (0, 0)])
    assert report.field.equilibrium == (sp.Rational(-7, 50),)
    assert report.verdict == "ISS"
    with pytest.raises(ValueError, match=r"'equilibrium' parameter of quick_check "
                       r"must be a point .* residual there is \[-7/50\]"):
        quick_check(model, a_box=[(-0.7, -0.7), (0, 0)], equilibrium=[0.0])
    # over a box the equilibrium moves with a1: no point serves the whole box
    with pytest.raises(ValueError, match=r"'equilibrium' parameter of quick_check"):
        quick_check(model, a_box=[(-1.0, 1.0), (0, 0)])


def test_auto_equilibrium_is_the_origin_when_it_is_one_else_the_nearest_root():
    assert check_iss(-xi + x, [xi], [x], equilibrium="auto",
                     layers=["linearization"]).field.equilibrium == (0,)
    # -(xi - 1)(xi + 2)(xi - 3) has roots 1, -2, 3; 1 is nearest the origin,
    # where the slope is -(1 + 2)(1 - 3) = 6 > 0: unstable, so not ISS
    f = -(xi - 1) * (xi + 2) * (xi - 3) + x
    report = check_iss(f, [xi], [x], equilibrium="auto", layers=["linearization"])
    assert report.field.equilibrium == (1,)
    assert report.verdict == "not ISS"


def test_closed_loop_checks_zero_dynamics_around_their_own_equilibrium():
    import _plants

    from hysteresis_ftc.systems import closed_loop

    plant = _plants.get("rho1_zero_dynamics")  # w' = -w + x1 + a2 cos(x1) / 5
    with warnings.catch_warnings():
        warnings.simplefilter("error", ISSWarning)
        loop = closed_loop(plant.model, **plant.truth(), x0=plant.x0, xi0=plant.xi0)
    from hysteresis_ftc.declare._record import block_info

    report = block_info(loop).params["iss"]
    assert report.verdict == "ISS"
    assert report.field.equilibrium == (sp.Rational(-7, 50),)  # a2 = -0.7


# --- documentation contract (as tests/test_contract.py for the package) -----

PUBLIC = {f"hysteresis_ftc.iss.{name}": getattr(iss, name) for name in iss.__all__}


@pytest.mark.parametrize("path", sorted(PUBLIC))
def test_public_name_has_numpydoc_docstring(path):
    obj = PUBLIC[path]
    if not (inspect.isclass(obj) or inspect.isfunction(obj)):
        return
    assert inspect.getdoc(obj), f"{path} has no docstring"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        doc = ClassDoc(obj) if inspect.isclass(obj) else FunctionDoc(obj)
    assert "".join(doc["Summary"]).strip()
    if inspect.isfunction(obj):
        params = [p.name for p in inspect.signature(obj).parameters.values()
                  if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
        names = set()
        for p in doc["Parameters"]:
            names.update(n.strip().lstrip("*") for n in p.name.split(","))
        assert not [p for p in params if p not in names]
        assert doc["Returns"]


def test_report_docstring_says_what_each_kind_is_worth():
    text = inspect.getdoc(iss._report)
    for kind in ("proof", "verified certificate", "numerical certificate", "evidence"):
        assert f'``"{kind}"``' in text
    assert ISSReport.__doc__.count("evidence") >= 1


@pytest.mark.parametrize("module", ["_check", "_linearization", "_robust_lmi", "_sos",
                                    "_region", "_falsify", "_report"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    mod = importlib.import_module(f"hysteresis_ftc.iss.{module}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


# --- the default check of closed_loop: quick layers, then SOS under a budget ------

def _loop_plant(psi, name):
    """A rho = 2 plant with the zero dynamics ``xi' = psi`` (no unknown a in them)."""
    return StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0], beta=[1, 1 + x1**2],
                               b_sign=[1, 1], xi=[xi], psi=[psi], phi_xi=[[0]],
                               name=name)


def _closed_loop_report(model, record):
    from hysteresis_ftc.declare._record import block_info
    from hysteresis_ftc.systems import closed_loop

    loop = closed_loop(model, a=[0.5], c=[5, 5])
    return block_info(loop).params["iss"], [w for w in record
                                               if issubclass(w.category, ISSWarning)]


def test_closed_loop_default_proves_iss_by_sos_without_warning():
    # the quick layers prove only local ISS of these zero dynamics; a degree-2
    # SOS certificate proves them ISS, so closed_loop must not warn
    model = _loop_plant(-xi - xi**3 / 3 + x1 * x2 / 2, "sos_iss")
    assert quick_check(model, a_box=[(0.5, 0.5)]).verdict == "locally ISS"
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        report, issued = _closed_loop_report(model, record)
    assert issued == []
    assert report.verdict == "ISS"
    assert [ev.layer for ev in report.layers] == ["linearization", "region", "sos"]
    assert report.layer("sos").kind == "verified certificate"
    assert report.layer("sos").degree == 2


def test_closed_loop_default_warns_on_zero_dynamics_only_locally_iss():
    # xi' = -xi + xi^3 + x1 is locally ISS at 0 but escapes from |xi| > 1
    model = _loop_plant(-xi + xi**3 + x1, "local_only")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        report, issued = _closed_loop_report(model, record)
    assert report.verdict == "locally ISS"
    assert report.layer("sos").result == "inconclusive"
    assert len(issued) == 1
    message = str(issued[0].message)
    assert message.startswith("ISS of the zero dynamics of 'local_only' is not proved "
                              "(verdict: 'locally ISS'; layers run: linearization, "
                              "region, sos).")
    assert "check_zero_dynamics(model, a_box=...) runs every layer" in message


def test_closed_loop_default_says_when_iss_is_refuted():
    model = _loop_plant(xi + x1, "unstable")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        report, issued = _closed_loop_report(model, record)
    assert report.verdict == "not ISS"
    assert [ev.layer for ev in report.layers] == ["linearization"]  # no SOS needed
    assert str(issued[0].message).startswith(
        "ISS of the zero dynamics of 'unstable' is refuted (verdict: 'not ISS').")


def test_the_default_check_is_cached_per_model_and_box():
    from hysteresis_ftc.declare._record import block_info
    from hysteresis_ftc.systems import closed_loop

    model = _loop_plant(-xi - xi**3 / 3 + x1 * x2 / 2, "cached")
    first = block_info(closed_loop(model, a=[0.5], c=[5, 5])).params["iss"]
    again = block_info(closed_loop(model, a=[0.5], c=[5, 5])).params["iss"]
    assert again is first


def test_without_cvxpy_the_warning_names_the_iss_extra(monkeypatch):
    from hysteresis_ftc.iss import _check, budgeted_check

    monkeypatch.setattr(_check, "_cvxpy_missing", lambda: True)
    model = _loop_plant(-xi - xi**3 / 3 + x1 * x2 / 2, "no_cvxpy")
    report = budgeted_check(model, a_box=[(0.5, 0.5)])
    assert [ev.layer for ev in report.layers] == ["linearization", "region"]
    with pytest.warns(ISSWarning, match=r"is not proved \(verdict: 'locally ISS'.*"
                      r"the SOS layer, which can prove global ISS, needs cvxpy and "
                      r"Clarabel: pip install 'hysteresis-ftc\[iss\]'"):
        warn_unless_iss(report)


def test_the_sos_search_keeps_to_its_time_budget():
    from hysteresis_ftc.iss import sos_certificate

    ev = sos_certificate(-xi**3 + x, [xi], [x], time_budget=1e-9)
    assert ev.result == "inconclusive"
    assert [a.outcome for a in ev.attempts] == ["skipped: the time budget was spent"] * 2
    assert "within the time budget of 1e-09 s (degree 2, 4 not completed)" in ev.summary
    with pytest.raises(ValueError, match="'time_budget' parameter of sos_certificate"):
        sos_certificate(-xi**3 + x, [xi], [x], time_budget=0.0)
    with pytest.raises(ValueError, match="'sos_budget' parameter of budgeted_check"):
        from hysteresis_ftc.iss import budgeted_check

        budgeted_check(_loop_plant(-xi + x1, "bad"), sos_budget=-1)
