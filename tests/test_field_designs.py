"""The field's designs as blocks of the toolbox: code, Jacobians, caches, study files.

Their equations are checked against implementations written from the
papers in ``test_dynamic_surface``, ``test_command_filtered``,
``test_prescribed_performance`` and ``test_nussbaum``; here, what makes them
blocks like the others: the generated loop code equals the blocks' own
functions (with the filter states), the blocks' Jacobians equal central
differences, the filtered designs' programs grow by the same few
assignments per step, each family is cached apart, study files name them by
model, and unknown control directions are refused where signs are needed.
"""

import doctest
import importlib
import textwrap

import _plants
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import StrictFeedbackModel, blocks, design
from hysteresis_ftc.codegen import _python as cg
from hysteresis_ftc.codegen._loop import CompiledLoop
from hysteresis_ftc.declare import kernel_of
from hysteresis_ftc.design import _backstepping
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.studies.sweep import load_study
from hysteresis_ftc.systems import closed_loop, paper

RHO3 = _plants.get("rho3_zero_dynamics")   # rho = 3, q = 2, one zero-dynamics state


def _controllers(model):
    """One block of each family for ``model``, with moderate constants."""
    c = [3.0] * model.rho
    return {
        "dynamic_surface": blocks.dynamic_surface_controller(model, c=c, tau=0.05),
        "command_filtered": blocks.command_filtered_controller(model, c=c, omega=40.0,
                                                               zeta=0.8),
        "prescribed_performance": blocks.prescribed_performance_controller(
            model, c=c, rho0=2.0, rho_inf=0.5, l=0.7),
        "nussbaum": blocks.nussbaum_controller(model, c=c),
    }


def _loop(family):
    ctrl = _controllers(RHO3.model)[family]
    return closed_loop(RHO3.model, **RHO3.truth(), x0=RHO3.x0, xi0=RHO3.xi0,
                       reference=sp.sin(sp.Symbol("t")) / 2, controller=ctrl,
                       Gamma_k=[0.5, 0.2, 0.3], failures=[None, Stuck(at=0.7, value=0.3)],
                       iss="off")


FAMILIES = ["dynamic_surface", "command_filtered", "prescribed_performance", "nussbaum"]


def _states(loop, n, seed, scale=0.1):
    rng = np.random.default_rng(seed)
    x0 = hf.initial_state(loop)
    return [x0 + rng.normal(scale=scale, size=x0.size) for _ in range(n)]


@pytest.mark.parametrize("family", FAMILIES)
def test_generated_code_equals_the_blocks_own_functions(family):
    loop = _loop(family)
    staged = CompiledLoop(loop, "python")
    source, params = cg.generate_source(staged)
    fns = cg.load(source, "python")
    for t in (0.0, 0.5, 1.2):
        for x in _states(loop, 3, seed=int(10 * t)):
            for got, want in ((fns["rhs"](t, x, params), staged.rhs(t, x)),
                              (fns["outputs"](t, x, params), staged.outputs(t, x))):
                scale = np.maximum(np.abs(want), 1.0)
                assert np.all(np.abs(np.asarray(got) - want) <= 1e-11 * scale)


def _block_functions(block):
    def f(t, xs, us):
        x, u = np.asarray(xs, float), np.asarray(us, float)
        dx = block.dynamics(t, x, u) if block.nstates else np.zeros(0)
        return np.asarray(dx, float), np.asarray(block.output(t, x, u), float)
    return f


@pytest.mark.parametrize("jacobian", ["symbolic", "differences"])
@pytest.mark.parametrize("family", FAMILIES)
def test_block_jacobian_equals_central_differences(family, jacobian):
    c = [3.0] * RHO3.rho
    make = getattr(blocks, f"{family}_controller")
    extra = {"prescribed_performance": dict(rho0=2.0, rho_inf=0.5, l=0.7)}.get(family, {})
    block = make(RHO3.model, c=c, jacobian=jacobian, **extra)
    kernel, f = kernel_of(block), _block_functions(block)
    rng = np.random.default_rng(4)
    for _ in range(3):
        t = float(rng.uniform(0.0, 3.0))
        xs = rng.uniform(-0.3, 0.3, size=block.nstates)
        us = rng.uniform(-0.3, 0.3, size=block.ninputs)
        Fx, Fu, Hx, Hu = kernel.jacobian(t, xs.tolist(), us.tolist())
        point = np.r_[xs, us]
        # central differences err by about h^2 f''' and eps |f| / h: the
        # filters' 1 / tau makes |uc_dot| reach 1e5 here
        f0, y0 = f(t, xs, us)
        for k in range(point.size):
            h = 1e-5 * (1.0 + abs(point[k]))
            up, down = point.copy(), point.copy()
            up[k] += h
            down[k] -= h
            (fu, yu), (fd, yd) = (f(t, v[:xs.size], v[xs.size:]) for v in (up, down))
            col_f, col_y = (fu - fd) / (2 * h), (yu - yd) / (2 * h)
            got_f = (Fx[:, k] if k < xs.size else Fu[:, k - xs.size])
            got_y = (Hx[:, k] if k < xs.size else Hu[:, k - xs.size])
            for got, want, value in ((got_f, col_f, f0), (got_y, col_y, y0)):
                bound = 1e-6 * (1.0 + np.abs(want)) + 1e-9 * np.abs(value)
                assert np.all(np.abs(got - want) <= bound), k


def test_the_filtered_programs_grow_by_the_same_assignments_per_step():
    # each step of dynamic surface and command filtering is a fixed handful of
    # assignments; the paper's program roughly doubles per step
    sizes = {name: [] for name in ("paper", "dynamic_surface", "command_filtered")}
    for rho in range(2, 9):
        xs = sp.symbols(f"x1:{rho + 1}")
        model = StrictFeedbackModel(
            x=list(xs), phi=[xs[0]**2 / (1 + xs[0]**2)]
            + [sp.sin(xs[i - 1]) * xs[i] / 3 for i in range(1, rho)],
            beta=[1 + xs[0]**2 / 2, 2 + sp.cos(xs[0])], b_sign=[1, 1])
        sizes["dynamic_surface"].append(len(
            design.design_dynamic_surface(model, cache=False).program))
        sizes["command_filtered"].append(len(
            design.design_command_filtered(model, cache=False).program))
        if rho <= 6:
            sizes["paper"].append(len(_backstepping._derive(model).assignments))
    for name in ("dynamic_surface", "command_filtered"):
        steps = np.diff(sizes[name])
        assert len(set(steps)) == 1 and steps[0] <= 15, (name, sizes[name])
    assert np.all(np.diff(sizes["paper"])[1:] > 40), sizes["paper"]


def test_each_family_is_derived_once_and_cached_apart(tmp_path, monkeypatch):
    monkeypatch.setenv("HYSTERESIS_FTC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(_backstepping, "_BY_KEY", {})
    model = paper.model()
    made = {name: getattr(design, f"design_{name}")(model) for name in FAMILIES}
    made["backstepping"] = design.design_backstepping(model)
    keys = {d.key for d in made.values()}
    assert len(keys) == 5 and all(d.origin == "derived" for d in made.values())
    stored = {p.stem for p in _backstepping.design_dir().glob("*.pickle")}
    assert stored == keys
    monkeypatch.setattr(_backstepping, "_BY_KEY", {})   # as in a new process
    again = design.design_command_filtered(paper.model())
    assert again.origin == "disk" and again.state_labels == made["command_filtered"].state_labels
    assert again.key == made["command_filtered"].key


# --------------------------------------------------------------------------
# unknown control directions

x1, x2 = sp.symbols("x1 x2")
UNSIGNED = StrictFeedbackModel(x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
                               beta=[2 + sp.sin(x1), sp.exp(x1)], b_sign=None)


def test_a_model_of_unknown_directions_describes_itself_apart():
    signed = StrictFeedbackModel(x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
                                 beta=[2 + sp.sin(x1), sp.exp(x1)], b_sign=[1, 1])
    assert UNSIGNED.b_sign is None and not UNSIGNED.known_signs and signed.known_signs
    assert UNSIGNED.describe()["b_sign"] is None
    assert UNSIGNED.structure_key() != signed.structure_key()


@pytest.mark.parametrize("b_sign", ["+-", [1, 0], [1], [True, 1]])
def test_b_sign_is_a_sequence_of_signs_or_none(b_sign):
    with pytest.raises(ValueError, match=r"The 'b_sign' parameter of StrictFeedbackModel "
                                         r"must be a sequence of 2 values in \{-1, \+1\}, "
                                         r"or None \(unknown control directions\)"):
        StrictFeedbackModel(x=[x1, x2], phi=[x1, x2], beta=[1, 2], b_sign=b_sign)


@pytest.mark.parametrize("name", ["backstepping", "dynamic_surface", "command_filtered",
                                  "prescribed_performance"])
def test_the_designs_that_need_signs_refuse_unknown_directions(name):
    with pytest.raises(ValueError, match=rf"The 'model' parameter of design_{name} must "
                                         r"be a StrictFeedbackModel with known control "
                                         r"directions"):
        getattr(design, f"design_{name}")(UNSIGNED)


def test_the_paper_loop_of_a_model_without_signs_is_refused_by_closed_loop():
    with pytest.raises(ValueError, match=r"The 'model' parameter of closed_loop must be a "
                                         r"StrictFeedbackModel with known control"):
        closed_loop(UNSIGNED, b=[1.0, 1.0], iss="off")


def test_the_plant_of_unknown_directions_needs_its_b_and_takes_either_sign():
    with pytest.raises(ValueError, match=r"The 'b' parameter of plant must be a sequence of "
                                         r"m = 2 nonzero floats: the model declares unknown"):
        blocks.plant(UNSIGNED)
    with pytest.raises(ValueError, match=r"The 'b' parameter of plant must be a sequence of "
                                         r"m = 2 nonzero floats"):
        blocks.plant(UNSIGNED, b=[1.0, 0.0])
    for b in ([1.0, 2.0], [-1.0, -0.5], [1.0, -1.0]):
        assert block_b(blocks.plant(UNSIGNED, b=b)) == b


def block_b(plant):
    return list(hf.declare.block_info(plant).params["b"])


# --------------------------------------------------------------------------
# study files


STUDY = """
[study]
name = "designs"
design = "grid"
outputs = ["max_abs_e_final"]

[loop]
case = 1

[loop.choices.controller]
paper = {{ model = "backstepping", c = [60.0, 60.0], Gamma = 0.0005 }}
dsc = {{ model = "dynamic_surface", c = [60.0, 60.0], Gamma = 0.0005, tau = 0.005 }}
cfb = {{ model = "command_filtered", c = [60.0, 60.0], Gamma = 0.0005, omega = 500.0, zeta = 1.0 }}
ppc = {{ model = "prescribed_performance", c = [60.0, 60.0], Gamma = 0.0005, \
rho0 = {rho0}, rho_inf = 0.01, l = 1.0 }}
nussbaum = {{ model = "nussbaum", c = [60.0, 60.0], Gamma = 0.0005 }}

[simulation]
t_final = 0.05
n_points = 11

[parameters]
controller = ["paper", "dsc", "cfb", "ppc", "nussbaum"]
"""


def test_study_files_name_each_design_by_its_model_and_vary_its_parameters(tmp_path):
    path = tmp_path / "designs.toml"
    path.write_text(textwrap.dedent(STUDY.format(rho0=1.0)))
    study = load_study(path)
    names = set(study.loop.names())
    assert {"controller.tau[0]", "controller.omega[0]", "controller.zeta[0]",
            "controller.rho0", "controller.rho_inf", "controller.l"} <= names
    for choice in ("paper", "dsc", "cfb", "ppc", "nussbaum"):
        built = study.loop.build({"controller": choice})
        assert {s.name for s in built.syslist} >= {"controller", "adaptation"}
    tau = study.loop.build({"controller": "dsc", "controller.tau[0]": 0.01})
    record = hf.declare.block_info(next(s for s in tau.syslist if s.name == "controller"))
    assert record.params["tau"].tolist() == [0.01]


def test_a_study_whose_funnel_misses_the_initial_error_is_refused_before_any_run(tmp_path):
    path = tmp_path / "designs.toml"
    path.write_text(textwrap.dedent(STUDY.format(rho0=0.2)))
    with pytest.raises(ValueError, match=r"rho0"):
        load_study(path).loop.check([{"controller": "ppc"}])


# --------------------------------------------------------------------------
# the examples of the docstrings run

MODULES = ["hysteresis_ftc.design._dynamic_surface", "hysteresis_ftc.design._command_filtered",
           "hysteresis_ftc.design._prescribed_performance", "hysteresis_ftc.design._nussbaum",
           "hysteresis_ftc.design._model", "hysteresis_ftc.blocks.controllers.dynamic_surface",
           "hysteresis_ftc.blocks.controllers.command_filtered",
           "hysteresis_ftc.blocks.controllers.prescribed_performance",
           "hysteresis_ftc.blocks.controllers.nussbaum",
           "hysteresis_ftc.studies.builtin.controller_comparison"]


@pytest.mark.parametrize("module", MODULES)
def test_docstring_examples_run(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


# -- leaving Python: the static designs export to C; the filtered ones are refused ----

@pytest.mark.parametrize("family", ["prescribed_performance", "nussbaum"])
def test_the_static_designs_export_to_c_and_step_as_their_blocks(family, tmp_path):
    # the exported step's command and errors are the loop's controller block's
    # at random points inside the funnel (paper's Case 3, the values (26))
    from _c_tools import need

    from hysteresis_ftc.codegen import export_c

    need("gcc")
    p = paper.PARAMETERS
    model = paper.model()
    extra = dict(rho0=1.0, rho_inf=0.01, l=1.0) if family == "prescribed_performance" else {}
    ctrl = blocks.CONTROLLERS[family](model, c=p["c"], Gamma=p["Gamma"], **extra)
    loop = paper.closed_loop_case(3, controller=ctrl)
    out = export_c(loop, tmp_path / "c", Ts=1e-3)
    step = out.load()
    subs = {s.name: s for s in loop.syslist}
    block, ref = subs["controller"], subs["reference"]
    rng = np.random.default_rng(2026)
    for _ in range(20):
        t = float(rng.uniform(0.0, 3.0))
        yr = ref.output(t, [], [])
        width = (1.0 - 0.01) * np.exp(-t) + 0.01
        values = {"x[0]": yr[0] + rng.uniform(-0.9, 0.9) * width,
                  "x[1]": float(rng.normal(scale=0.5))}
        a_hat = 1.0 + rng.normal(scale=0.3, size=out.estimates["a_hat"])
        k_hat = 0.5 + rng.normal(scale=0.2, size=out.estimates["k_hat"])
        step.set_estimates(a_hat, k_hat)
        values.update({f"a_hat[{i}]": v for i, v in enumerate(a_hat)})
        values.update({f"k_hat[{i}]": v for i, v in enumerate(k_hat)})
        values.update({f"yr[{k}]": v for k, v in enumerate(yr)})
        c_out = dict(zip(block.output_labels,
                         block.output(t, [], [values.get(s, 0.0) for s in block.input_labels])))
        status, u = step.step(t, [values[s] for s in out.inputs])
        assert status == 0
        want = np.array([c_out[f"uc[{j}]"] for j in range(len(u))])
        assert np.allclose(u, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        assert np.allclose(step.errors(), [c_out[s] for s in out.errors], rtol=1e-12,
                           atol=1e-12)


@pytest.mark.parametrize("family", ["dynamic_surface", "command_filtered"])
def test_the_filtered_designs_are_refused_by_the_c_export_naming_their_states(family,
                                                                              tmp_path):
    # the digital step holds the update laws' estimates only, not a controller's
    # own states: one clear error naming them, and nothing written
    from hysteresis_ftc.codegen import NotExportableError, export_c

    ctrl = blocks.CONTROLLERS[family](paper.model(), c=paper.PARAMETERS["c"],
                                      Gamma=paper.PARAMETERS["Gamma"])
    loop = paper.closed_loop_case(3, controller=ctrl)
    first = "s[0]" if family == "dynamic_surface" else "x_c[0]"
    with pytest.raises(NotExportableError, match=r"block 'controller' has states \("
                       + first.replace("[", r"\[").replace("]", r"\]")):
        export_c(loop, tmp_path / "c", Ts=1e-3)
    assert not (tmp_path / "c").exists() or not any((tmp_path / "c").iterdir())
