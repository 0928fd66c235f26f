"""The controller exported as C: against a hand-written law, and as code for targets.

The reference of the first tests is independent of the design and of the
exporter: the paper's control law (5)-(11) and update laws (12)-(13)
written here by hand, in numpy for the paper's plant (25) and on sympy
expression trees for a relative-degree-3 plant with zero dynamics and
``b_sign = [1, -1]``, evaluated at random states, estimates and times
against the exported step built by the host's compiler. The others check
what the code is (C99, ``<math.h>`` only, no allocation, loop, recursion or
global, every name prefixed, warning-free under gcc and clang), that it
computes what the loop's own controller block computes for every
controller and gain reading, what it does with inputs and results that are
not finite, and its errors for bad arguments.
"""

from __future__ import annotations

import ctypes
import math
import re
from pathlib import Path

import _plants
import control as ct
import numpy as np
import pytest
import sympy as sp
from _c_tools import need, precision_flags, run

from hysteresis_ftc import StrictFeedbackModel, blocks, gains
from hysteresis_ftc.codegen import NotExportableError, export_c
from hysteresis_ftc.declare import block_info
from hysteresis_ftc.systems import closed_loop, paper

RNG_SEED = 20260519
P = paper.PARAMETERS


@pytest.fixture(scope="module")
def paper_export(tmp_path_factory):
    loop = paper.closed_loop_case(1)
    return export_c(loop, tmp_path_factory.mktemp("paper"), Ts=1e-3)


# -- the paper's law, by hand ----------------------------------------------------

def hand_paper_law(t, x, a_hat, k_hat, *, c1=60.0, c2=60.0, Gamma=P["Gamma"],
                   Gamma_k=P["Gamma_k"]):
    """(5)-(13) for the plant (25), rho = 2, m = 2, q = 1, b_sign = [1, 1].

    Returns the commands, the error coordinates and the rates of the estimates.
    """
    x1, x2 = x
    a, (k1, k21, k22) = a_hat[0], k_hat
    yr0, yr1, yr2 = math.sin(3 * t), 3 * math.cos(3 * t), -9 * math.sin(3 * t)
    g = math.exp(2.5 * math.atan(t))                      # bounded high gain of (8)
    phi1, phi2 = 1 + x1**2, 1 + math.sin(x1)
    beta1, beta2 = 1.9 + 0.1 * math.sin(x1), math.exp(x1)
    delta = 0.4 * x1**2
    z1 = x1 - yr0                                          # (5)
    alpha1 = -c1 * z1 - phi1 * a                           # (6)
    tau1 = phi1 * z1
    da1_dx1, da1_dyr0, da1_da = -c1 - 2 * x1 * a, c1, -phi1
    z2 = x2 - yr1 - alpha1                                 # (5)
    omega2 = phi2 - da1_dx1 * phi1                         # (9)
    tau2 = tau1 + omega2 * z2
    alpha2 = (-omega2 * a - z1 - c2 * z2 + yr2 + da1_dx1 * x2 + da1_dyr0 * yr1
              + da1_da * Gamma * tau2
              - g * z2 - g * delta**2 * z2 - g * (beta1**2 + beta2**2) * z2)   # (8)
    omega = np.array([alpha2, beta1, beta2])               # (10)
    k_omega = k1 * alpha2 + k21 * beta1 + k22 * beta2
    uc = np.array([k_omega / beta1, k_omega / beta2])      # (11), sign(b_j) = 1
    a_rate = np.array([Gamma * tau2])                      # (12)
    k_rate = -Gamma_k * omega * z2                         # (13), Gamma_k = 1e-4 I
    return uc, np.array([z1, z2]), a_rate, k_rate


def _random_point(rng, n_a, n_k):
    t = float(rng.uniform(0.0, 10.0))
    x = rng.normal(scale=0.4, size=2)
    return t, x, 1.5 + rng.normal(scale=0.3, size=n_a), np.r_[0.4, 0.0, 0.0] + rng.normal(
        scale=0.2, size=n_k)


def _close(actual, expected, rtol):
    """``|actual - expected| <= rtol * max(1, |expected|)``, entry by entry."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = np.maximum(1.0, np.abs(expected))
    return np.all(np.abs(actual - expected) <= rtol * scale), np.max(
        np.abs(actual - expected) / scale)


def test_paper_step_matches_the_hand_written_law(paper_export):
    step = paper_export.load()
    rng = np.random.default_rng(RNG_SEED)
    Ts = paper_export.Ts
    for _ in range(200):
        t, x, a_hat, k_hat = _random_point(rng, 1, 3)
        step.set_estimates(a_hat, k_hat)
        status, u = step.step(t, x)
        uc, z, a_rate, k_rate = hand_paper_law(t, x, a_hat, k_hat)
        assert status == 0
        ok, err = _close(u, uc, 1e-11)
        assert ok, (t, x, a_hat, k_hat, err)
        ok, err = _close(step.errors(), z, 1e-11)
        assert ok, err
        a_next, k_next = step.estimates()
        ok, err = _close(np.r_[a_next, k_next],
                         np.r_[a_hat + Ts * a_rate, k_hat + Ts * k_rate], 1e-12)
        assert ok, err


def test_paper_estimates_follow_the_hand_written_update_laws_period_after_period(
        paper_export):
    # From the loop's initial estimates (26), one period at a time, the
    # hand-written forward Euler sum of (12)-(13) and the step's estimates
    # agree to 1e-12 after every period.
    step = paper_export.load()
    step.init()
    a_hat, k_hat = np.array(P["a_hat0"], float), np.array(P["k_hat0"], float)
    rng = np.random.default_rng(RNG_SEED + 1)
    for k in range(300):
        t = k * paper_export.Ts
        x = np.array([math.sin(3 * t), 3 * math.cos(3 * t)]) + rng.normal(scale=0.05,
                                                                          size=2)
        status, u = step.step(t, x)
        uc, _, a_rate, k_rate = hand_paper_law(t, x, a_hat, k_hat)
        a_hat, k_hat = a_hat + paper_export.Ts * a_rate, k_hat + paper_export.Ts * k_rate
        assert status == 0 and _close(u, uc, 1e-11)[0]
        ok, err = _close(np.r_[step.estimates()], np.r_[a_hat, k_hat], 1e-12)
        assert ok, (k, err)
    assert not np.allclose(k_hat, P["k_hat0"], rtol=0, atol=1e-9)  # they moved


# -- a relative-degree-3 plant with zero dynamics, by hand on expression trees ----

t_s = sp.Symbol("t")
X = sp.symbols("x1:4")
W = sp.Symbol("w")


def rho3_model():
    """rho = 3, q = 2, m = 2, one zero-dynamics state, b_sign = [1, -1]."""
    x1, x2, x3 = X
    return StrictFeedbackModel(
        x=list(X), xi=[W], t=t_s,
        phi=[[sp.sin(x1), 0], [x1 / 2, sp.sin(x2)], [sp.cos(x1), x3 / 2]],
        phi0=sp.Rational(3, 10) * sp.sin(W),
        beta=[1 + sp.cos(x1)**2 / 2, 2 + sp.sin(x3)], b_sign=[1, -1],
        delta=sp.Rational(3, 10) * (1 + x1**2),
        psi=[-W + x1], phi_xi=[[0, sp.Rational(1, 10) * sp.cos(x2)]],
        name="rho3 export test")


RHO3 = dict(c=[3.0, 4.0, 5.0], Gamma=[[0.7, 0.1], [0.1, 0.4]], Gamma_k=0.2,
            a_hat0=[0.1, -0.2], k_hat0=[1.0, 0.1, -0.1])


def hand_rho3_law():
    """(5)-(13) for :func:`rho3_model`, step by step on sympy trees.

    The partial derivatives are sympy's of the trees (no program); the last
    step carries ``z_2 d(alpha_1)/d(a_hat) Gamma omega_3`` (Theory, item 6).
    Returns a numpy function of ``(t, x1, x2, x3, w, a1, a2, k1, k2, k3)``
    giving ``uc1, uc2, z1, z2, z3, a_hat_dot1, a_hat_dot2, k_hat_dot1..3``.
    """
    x1, x2, x3 = X
    a = sp.Matrix(sp.symbols("a1 a2"))
    k = sp.Matrix(sp.symbols("k1 k2 k3"))
    c1, c2, c3 = RHO3["c"]
    G = sp.Matrix(RHO3["Gamma"])
    Gk = RHO3["Gamma_k"] * sp.eye(3)
    yr = [sp.diff(sp.sin(3 * t_s), t_s, n) for n in range(4)]
    Y = sp.symbols("y0:4")  # the reference's derivatives, as symbols for the partials
    phi = [sp.Matrix([sp.sin(x1), 0]), sp.Matrix([x1 / 2, sp.sin(x2)]),
           sp.Matrix([sp.cos(x1), x3 / 2])]
    phi0 = sp.Rational(3, 10) * sp.sin(W)
    beta = [1 + sp.cos(x1)**2 / 2, 2 + sp.sin(x3)]
    delta = sp.Rational(3, 10) * (1 + x1**2)
    g = sp.exp(sp.Rational(5, 2) * sp.atan(t_s))

    def da(e):
        return sp.Matrix([[sp.diff(e, s) for s in a]])

    z1 = x1 - Y[0]                                                     # (5)
    alpha1 = -c1 * z1 - (phi[0].T * a)[0]                              # (6)
    tau1 = phi[0] * z1
    z2 = x2 - Y[1] - alpha1                                            # (5)
    w2 = phi[1] - sp.diff(alpha1, x1) * phi[0]                         # (6)
    tau2 = tau1 + w2 * z2
    alpha2 = (-z1 - c2 * z2 - (w2.T * a)[0]
              + sp.diff(alpha1, x1) * x2 + sp.diff(alpha1, Y[0]) * Y[1]
              + (da(alpha1) * G * tau2)[0])                            # (6)
    z3 = x3 - Y[2] - alpha2                                            # (5)
    w3 = phi[2] - sp.diff(alpha2, x1) * phi[0] - sp.diff(alpha2, x2) * phi[1]   # (9)
    tau3 = tau2 + w3 * z3
    alpha3 = (-phi0 - (w3.T * a)[0] - z2 - c3 * z3 + Y[3]
              + sum(sp.diff(alpha2, X[j]) * X[j + 1] + sp.diff(alpha2, Y[j]) * Y[j + 1]
                    for j in range(2))
              + (da(alpha2) * G * tau3)[0]
              + (z2 * da(alpha1) * G * w3)[0]                          # Theory, item 6
              - g * z3 - g * delta**2 * z3 - g * (beta[0]**2 + beta[1]**2) * z3)  # (8)
    omega = sp.Matrix([alpha3, *beta])                                  # (10)
    k_omega = (k.T * omega)[0]
    uc = [k_omega / beta[0], -k_omega / beta[1]]                       # (11), signs 1, -1
    a_rate = G * tau3                                                  # (12)
    k_rate = -Gk * omega * z3                                          # (13)
    outs = [*uc, z1, z2, z3, *a_rate, *k_rate]
    outs = [sp.sympify(e).subs(dict(zip(Y, yr))) for e in outs]
    return sp.lambdify((t_s, *X, W, *a, *k), outs, "math")


def test_relative_degree_3_step_with_zero_dynamics_matches_the_hand_written_law(tmp_path):
    model = rho3_model()
    loop = closed_loop(model, a=[0.8, -0.5], b=[1.3, -0.9], x0=[0.2, 0.0, 0.0],
                       xi0=[0.3], iss="off", **RHO3)
    export = export_c(loop, tmp_path, Ts=2e-3)
    assert export.inputs == ("x[0]", "x[1]", "x[2]", "xi[0]")
    assert export.estimates == {"a_hat": 2, "k_hat": 3}
    step = export.load()
    law = hand_rho3_law()
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(150):
        t = float(rng.uniform(0.0, 10.0))
        x = rng.normal(scale=0.4, size=4)
        a_hat, k_hat = rng.normal(scale=0.5, size=2), np.r_[1.0, 0, 0] + rng.normal(
            scale=0.3, size=3)
        step.set_estimates(a_hat, k_hat)
        status, u = step.step(t, x)
        ref = np.array(law(t, *x, *a_hat, *k_hat), dtype=float)
        assert status == 0
        ok, err = _close(u, ref[:2], 1e-11)
        assert ok, (t, x, err)
        ok, err = _close(step.errors(), ref[2:5], 1e-11)
        assert ok, err
        ok, err = _close(np.r_[step.estimates()],
                         np.r_[a_hat, k_hat] + export.Ts * ref[5:], 1e-12)
        assert ok, err


def test_single_precision_step_is_the_law_to_float_accuracy(tmp_path):
    export = export_c(paper.closed_loop_case(1), tmp_path, Ts=1e-3, precision="float")
    step = export.load()
    rng = np.random.default_rng(RNG_SEED + 4)
    worst = 0.0
    for _ in range(100):
        t, x, a_hat, k_hat = _random_point(rng, 1, 3)
        a32, k32 = (np.float32(a_hat).astype(float), np.float32(k_hat).astype(float))
        x32 = np.float32(x).astype(float)
        step.set_estimates(a32, k32)
        status, u = step.step(t, x32)
        uc = hand_paper_law(t, x32, a32, k32)[0]
        assert status == 0
        # the command is a sum of terms up to 1e4 that cancel to about 1e3
        worst = max(worst, _close(u, uc, 1.0)[1])
    assert worst < 5e-4, worst


# -- what the code is --------------------------------------------------------------

def _loops():
    """Every kind of loop the export takes, by name."""
    md = paper.model()
    base = dict(paper.TRUTH, x0=P["x0"], actuators=P["actuators"])
    adapt = dict(Gamma=P["Gamma"], Gamma_k=P["Gamma_k"], a_hat0=P["a_hat0"],
                 k_hat0=P["k_hat0"])
    yield "paper", lambda: paper.closed_loop_case(3)
    for g in ("literal", "constant", gains.polynomial(2.0)):
        label = g if isinstance(g, str) else g.name
        yield f"gain {label}", lambda g=g: paper.closed_loop_case(1, gain=g)
    yield "nominal", lambda: closed_loop(
        md, controller=blocks.nominal_controller(md, c=60.0, a_hat0=[1.5],
                                                 k_hat0=[0.4, 0.0, 0.0]), **base)
    yield "no_high_gain", lambda: closed_loop(
        md, controller=blocks.no_high_gain_controller(md, c=60.0, Gamma=P["Gamma"]),
        **base, **{k: v for k, v in adapt.items() if k != "Gamma"})
    for eps in (None, 0.05):
        yield f"sign_robust eps={eps}", lambda eps=eps: closed_loop(
            md, controller=blocks.sign_robust_controller(
                md, c=60.0, Gamma=P["Gamma"], K0=1.0, boundary_layer=eps),
            lag=1e-3, **base, **{k: v for k, v in adapt.items() if k != "Gamma"})
    yield "rho1 zero dynamics", lambda: closed_loop(
        _plants.get("rho1_zero_dynamics").model, **_plants.get("rho1_zero_dynamics").truth(),
        x0=[0.4], xi0=[-0.5], iss="off")
    yield "rho2 three inputs", lambda: closed_loop(
        _plants.get("rho2_three_inputs").model, **_plants.get("rho2_three_inputs").truth(),
        x0=[0.3, -0.2], iss="off")
    yield "rho3 zero dynamics", lambda: closed_loop(
        rho3_model(), a=[0.8, -0.5], b=[1.3, -0.9], x0=[0.2, 0, 0], xi0=[0.3],
        iss="off", **RHO3)
    yield "own controller", _pd_loop


def _pd_loop(gains=("kp", "kd")):
    """A user's controller block by equations: a PD law on the tracking error,
    ``uc_j = -(kp z1 + kd (x2 - yr1)) / 2`` with ``kp = 40``, ``kd = 12`` (no
    adaptation), its gains named ``gains``, in the paper's loop."""
    x1, x2, yr0, yr1 = sp.symbols("x[0] x[1] yr[0] yr[1]")
    kp, kd = sp.symbols(gains)
    law = -(kp * (x1 - yr0) + kd * (x2 - yr1)) / 2
    ctrl = blocks.equations_block(
        name="controller", inputs=[x1, x2, yr0, yr1],
        outputs={"uc[0]": law, "uc[1]": law, "uc_dot[0]": 0, "uc_dot[1]": 0,
                 "z[0]": x1 - yr0},
        params={kp: 40.0, kd: 12.0})
    return closed_loop(paper.model(), controller=ctrl, **paper.TRUTH, x0=P["x0"], lag=1e-3)


LOOPS = dict(_loops())


@pytest.fixture(scope="module", params=sorted(LOOPS))
def exported(request, tmp_path_factory):
    """Each kind of loop, exported in both precisions."""
    loop = LOOPS[request.param]()
    out = {}
    for precision in ("double", "float"):
        out[precision] = export_c(loop, tmp_path_factory.mktemp(precision), Ts=1e-3,
                                  precision=precision)
    return request.param, loop, out


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_exported_code_builds_without_a_warning(exported, compiler, tmp_path):
    cc = need(compiler)
    _, _, out = exported
    for precision, export in out.items():
        run([cc, *precision_flags(precision), "-O2", "-c", export.source,
             "-I", export.directory, "-o", tmp_path / f"{precision}.o"])


def test_exported_code_is_c99_with_math_h_only_no_loop_no_allocation(exported):
    for export in exported[2].values():
        text = export.source.read_text()
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        assert re.findall(r"#include\s*(\S+)", code) == ["<math.h>", f'"{export.name}.h"']
        header = re.sub(r"/\*.*?\*/", "", export.header.read_text(), flags=re.S)
        assert "#include" not in header
        for word in ("for", "while", "do", "goto", "malloc", "calloc", "realloc", "free",
                     "alloca", "static"):
            assert not re.search(rf"\b{word}\b", code), word
        assert "[]" not in re.sub(r"\w+\s+\w+\[\]", "", code)  # no variable-length array


def test_exported_object_defines_only_prefixed_functions_and_calls_only_libm(exported,
                                                                             tmp_path):
    cc, nm = need("gcc"), need("nm")
    libm = {"sin", "cos", "tan", "exp", "log", "atan", "sqrt", "pow", "fabs", "sinh",
            "cosh", "tanh", "asin", "acos", "cbrt", "atan2"}
    libm |= {f"{f}f" for f in libm}
    for precision, export in exported[2].items():
        obj = tmp_path / f"{precision}.o"
        run([cc, *precision_flags(precision), "-O0", "-c", export.source, "-o", obj])
        symbols = [line.split() for line in run([nm, obj]).stdout.splitlines()]
        defined = {s[-1]: s[-2] for s in symbols if len(s) == 3}
        undefined = {s[-1] for s in symbols if len(s) == 2 and s[0] == "U"}
        n = export.name
        # functions only (T): no data, no bss, no mutable global; and no
        # call of one of its own functions by another (no recursion)
        assert defined == {f"{n}_{f}": "T" for f in ("init", "step", "estimates", "errors")}
        assert undefined <= libm, undefined


def test_exported_step_is_the_loop_controller_block(exported):
    # every controller and reading: the C command, errors and estimates one
    # period later are what the loop's own blocks give at random points
    name, loop, out = exported
    subs = {s.name: s for s in loop.syslist}
    ctrl, ref, adapt = subs["controller"], subs["reference"], subs.get("adaptation")
    step = out["double"].load()
    rng = np.random.default_rng(RNG_SEED + 5)
    model = block_info(loop).params["model"]
    names = [f"x[{i}]" for i in range(model.rho)] + [f"xi[{i}]" for i in range(model.nz)]
    for _ in range(30):
        t = float(rng.uniform(0.0, 8.0))
        values = dict(zip(names, rng.normal(scale=0.3, size=len(names))))
        if adapt is not None:
            a_hat = rng.normal(scale=0.5, size=out["double"].estimates["a_hat"]) + 1.0
            k_hat = rng.normal(scale=0.2, size=out["double"].estimates["k_hat"]) + 0.5
            step.set_estimates(a_hat, k_hat)
            values.update({f"a_hat[{i}]": v for i, v in enumerate(a_hat)})
            values.update({f"k_hat[{i}]": v for i, v in enumerate(k_hat)})
        values.update({f"yr[{k}]": v for k, v in enumerate(ref.output(t, [], []))})
        u_in = [values.get(lab, 0.0) for lab in ctrl.input_labels]
        c_out = dict(zip(ctrl.output_labels, ctrl.output(t, [], u_in)))
        measured = [values[s] for s in out["double"].inputs]
        status, u = step.step(t, measured)
        assert status == 0, name
        want = [c_out[f"uc[{j}]"] for j in range(len(u))]
        assert _close(u, want, 1e-12)[0], (name, u, want)
        z_want = [c_out[s] for s in out["double"].errors]
        assert _close(step.errors(), z_want, 1e-12)[0], name
        if adapt is not None:
            state = np.r_[a_hat, k_hat]
            rates = adapt.dynamics(t, state, [c_out[s] for s in
                                              [*(f"tau[{i}]" for i in range(len(a_hat))),
                                               *(f"omega[{i}]" for i in range(len(k_hat))),
                                               f"z[{len(out['double'].errors) - 1}]"]])
            assert _close(np.r_[step.estimates()], state + 1e-3 * rates, 1e-13)[0], name


def test_state_struct_of_ctypes_is_the_header_s(paper_export, tmp_path):
    cc = need("gcc")
    for precision in ("double", "float"):
        export = export_c(paper.closed_loop_case(1), tmp_path / precision, Ts=1e-3,
                          precision=precision)
        main = tmp_path / f"size_{precision}.c"
        main.write_text(f'#include <stdio.h>\n#include "{export.name}.h"\n'
                        f"int main(void) {{ printf(\"%u\", (unsigned)sizeof"
                        f"({export.name}_state)); return 0; }}\n")
        run([cc, *precision_flags(precision), "-I", export.directory, main,
             "-o", tmp_path / "size"])
        size = int(run([tmp_path / "size"]).stdout)
        assert size == ctypes.sizeof(export.load().State), precision


def test_two_controllers_in_one_program(tmp_path):
    # no global state: two exports (different names and precisions) link
    # into one program and each gives what its own library gives
    cc = need("gcc")
    a = export_c(paper.closed_loop_case(1), tmp_path / "a", Ts=1e-3, name="left")
    b = export_c(paper.closed_loop_case(2, c=[30.0, 40.0]), tmp_path / "b", Ts=2e-3,
                 name="right", precision="float")
    main = tmp_path / "main.c"
    main.write_text("""\
#include <stdio.h>
#include "left.h"
#include "right.h"
int main(void)
{
    left_state l1, l2;
    right_state r;
    left_real xl[LEFT_N_X] = {0.25, -0.5}, ul[LEFT_N_U];
    right_real xr[RIGHT_N_X] = {0.25f, -0.5f}, ur[RIGHT_N_U];
    int k;
    left_init(&l1);
    left_init(&l2);
    right_init(&r);
    for (k = 0; k < 5; ++k) {
        left_step(&l1, k * LEFT_TS, xl, ul);
        right_step(&r, k * RIGHT_TS, xr, ur);
    }
    left_step(&l2, 0.0, xl, ul);
    printf("%.17g %.17g %.17g %.17g\\n", ul[0], ul[1], (double)ur[0], (double)ur[1]);
    left_step(&l1, 5 * LEFT_TS, xl, ul);
    printf("%.17g %.17g\\n", ul[0], ul[1]);
    return 0;
}
""")
    run([cc, *precision_flags("double"), "-I", a.directory, "-I", b.directory, main,
         a.source, b.source, "-lm", "-o", tmp_path / "both"])
    first, second = (np.array(line.split(), float) for line in
                     run([tmp_path / "both"]).stdout.splitlines())
    la, rb = a.load(), b.load()
    for k in range(5):
        la.step(k * 1e-3, [0.25, -0.5])
        _, ur = rb.step(k * 2e-3, [0.25, -0.5])
    fresh = a.load()
    _, ul0 = fresh.step(0.0, [0.25, -0.5])
    np.testing.assert_allclose(first, np.r_[ul0, ur], rtol=1e-15)
    _, ul5 = la.step(5e-3, [0.25, -0.5])
    np.testing.assert_allclose(second, ul5, rtol=1e-15)


def test_cmake_builds_the_static_library(paper_export, tmp_path):
    cmake = need("cmake")
    need("cc")
    app = tmp_path / "app"
    app.mkdir()
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.10)\nproject(app C)\n"
        f"add_subdirectory({paper_export.directory} controller)\n"
        "add_executable(app main.c)\ntarget_link_libraries(app controller)\n")
    (app / "main.c").write_text(
        '#include <stdio.h>\n#include "controller.h"\n'
        "int main(void) { controller_state s; controller_real x[CONTROLLER_N_X] = {0.3, 0.0};"
        " controller_real u[CONTROLLER_N_U]; int status; controller_init(&s);"
        " status = controller_step(&s, 0.0, x, u);"
        ' printf("%d %.17g\\n", status, u[0]); return 0; }\n')
    build = tmp_path / "build"
    run([cmake, "-S", app, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
         "-DCMAKE_C_FLAGS=-Wall -Wextra -Wpedantic -Werror"])
    run([cmake, "--build", build])
    status, u0 = run([build / "app"]).stdout.split()
    assert int(status) == 0
    _, u = paper_export.load().step(0.0, [0.3, 0.0])
    assert float(u0) == pytest.approx(u[0], rel=1e-15)


def test_reference_as_an_input_is_the_printed_reference_fed_in(tmp_path):
    loop = paper.closed_loop_case(1)
    by_expr = export_c(loop, tmp_path / "expr", Ts=1e-3).load()
    export = export_c(loop, tmp_path / "input", Ts=1e-3, reference="input")
    assert export.references == ("yr[0]", "yr[1]", "yr[2]")
    by_input = export.load()
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(20):
        t, x = float(rng.uniform(0, 9)), rng.normal(scale=0.3, size=2)
        yr = [math.sin(3 * t), 3 * math.cos(3 * t), -9 * math.sin(3 * t)]
        s1, u1 = by_expr.step(t, x)
        s2, u2 = by_input.step(t, x, yr)
        assert s1 == s2 == 0
        np.testing.assert_allclose(u2, u1, rtol=1e-12)
        np.testing.assert_allclose(np.r_[by_input.estimates()], np.r_[by_expr.estimates()],
                                   rtol=1e-14)


def test_the_deployment_page_shows_the_code_export_c_writes(paper_export):
    # the excerpt of the step on the Deployment page is lines of the generated code
    page = (Path(__file__).resolve().parents[1] / "docs" / "user_guide"
            / "deployment.rst").read_text()
    excerpt = page.split("The step of the paper's controller reads, in part:")[1]
    excerpt = excerpt.split(".. code-block:: c")[1].split("\nThe interface")[0]
    lines = [ln.strip() for ln in excerpt.strip().splitlines() if ln.strip()]
    source = [ln.strip() for ln in paper_export.source.read_text().splitlines()]
    assert len(lines) >= 8
    where = [source.index(ln) for ln in lines]  # every line, in the source's order
    assert where == sorted(where)


# -- inputs and results that are not finite ------------------------------------------

def test_a_step_on_inputs_that_are_not_finite_holds_the_last_command(paper_export):
    step = paper_export.load()
    status, u = step.step(0.0, [0.3, 0.0])
    before = np.r_[step.estimates()]
    assert status == 0
    for bad_t, bad_x in ((0.001, [math.nan, 0.0]), (0.001, [0.3, math.inf]),
                         (math.nan, [0.3, 0.0])):
        status, held = step.step(bad_t, bad_x)
        assert status == 1
        np.testing.assert_array_equal(held, u)
        np.testing.assert_array_equal(np.r_[step.estimates()], before)


def test_a_step_whose_result_is_not_finite_holds_the_last_command(paper_export):
    # beta_2 = exp(x1) overflows at x1 = 800: the command is not finite
    step = paper_export.load()
    status, u = step.step(0.0, [0.3, 0.0])
    before = np.r_[step.estimates()]
    status, held = step.step(0.001, [800.0, 0.0])
    assert status == 2
    np.testing.assert_array_equal(held, u)
    np.testing.assert_array_equal(np.r_[step.estimates()], before)
    status, _ = step.step(0.001, [0.3, 0.0])  # and it goes on
    assert status == 0


# -- bad arguments: one clear error each, nothing written --------------------------------

@pytest.fixture(scope="module")
def loop1():
    return paper.closed_loop_case(1)


def _nothing_in(path):
    return not path.exists() or not any(path.iterdir())


@pytest.mark.parametrize("value, exc", [("half", ValueError), ("Double", ValueError),
                                        (32, ValueError)])
def test_an_unknown_precision_is_refused(loop1, tmp_path, value, exc):
    with pytest.raises(exc, match=r"The 'precision' parameter of export_c must be one of "
                       r"\['double', 'float'\]"):
        export_c(loop1, tmp_path / "out", Ts=1e-3, precision=value)
    assert _nothing_in(tmp_path / "out")


@pytest.mark.parametrize("value, exc", [(0.0, ValueError), (-1e-3, ValueError),
                                        (math.inf, ValueError), (math.nan, ValueError),
                                        ("1ms", TypeError), (None, TypeError)])
def test_a_period_that_is_not_positive_and_finite_is_refused(loop1, tmp_path, value, exc):
    with pytest.raises(exc, match=r"The 'Ts' parameter of export_c must be a finite "
                       r"float > 0"):
        export_c(loop1, tmp_path / "out", Ts=value)
    assert _nothing_in(tmp_path / "out")


@pytest.mark.parametrize("value", ["Controller", "1ctrl", "int", "a-b", "x" * 21, ""])
def test_a_name_that_is_no_prefix_is_refused(loop1, tmp_path, value):
    with pytest.raises(ValueError, match=r"The 'name' parameter of export_c must be 1 to "
                       r"20 lower-case"):
        export_c(loop1, tmp_path / "out", Ts=1e-3, name=value)
    assert _nothing_in(tmp_path / "out")


@pytest.mark.filterwarnings("ignore:Output.s. specified as ignored:UserWarning")
def test_a_controller_that_cannot_be_printed_is_refused_naming_the_block(tmp_path):
    md = paper.model()
    plain = ct.nlsys(None, lambda t, x, u, p: np.r_[-u[0], -u[0], 0.0, 0.0],
                     name="controller", inputs=["x[0]"],
                     outputs=["uc[0]", "uc[1]", "uc_dot[0]", "uc_dot[1]"])
    loop = closed_loop(md, controller=plain, **paper.TRUTH, x0=P["x0"], lag=1e-3)
    with pytest.raises(NotExportableError, match=r"The 'loop' parameter of export_c must "
                       r"be a loop whose controller is declared by equations\. Got a loop "
                       r"whose block 'controller' is a plain control\.nlsys"):
        export_c(loop, tmp_path / "out", Ts=1e-3)
    assert _nothing_in(tmp_path / "out")


@pytest.mark.filterwarnings("ignore:Output.s. specified as ignored:UserWarning")
def test_a_controller_whose_command_reads_a_rate_is_refused(tmp_path):
    md = paper.model()
    x1, x1_dot, k = sp.symbols("x[0] x_dot[0] k")
    ctrl = blocks.equations_block(
        name="controller", inputs=[x1, x1_dot],
        outputs={"uc[0]": -k * x1 - x1_dot, "uc[1]": -k * x1, "uc_dot[0]": 0,
                 "uc_dot[1]": 0}, params={k: 5.0})
    loop = closed_loop(md, controller=ctrl, **paper.TRUTH, x0=P["x0"], lag=1e-3)
    with pytest.raises(NotExportableError, match=r"block 'controller' reads the rate "
                       r"'x_dot\[0\]', which a sampled controller does not have"):
        export_c(loop, tmp_path / "out", Ts=1e-3)


def test_not_a_closed_loop_is_refused(tmp_path):
    with pytest.raises(TypeError, match=r"The 'loop' parameter of export_c must be a loop "
                       r"from hysteresis_ftc.systems.closed_loop"):
        export_c(blocks.reference(sp.sin(t_s)), tmp_path, Ts=1e-3)


def test_a_directory_that_cannot_be_written_is_refused_and_left_clean(loop1, tmp_path):
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a directory")
    for target in (blocker / "out", blocker, tmp_path / "new" / "deeper" / "file.txt" / "x"):
        if target.name == "x":
            (tmp_path / "new" / "deeper").mkdir(parents=True)
            (tmp_path / "new" / "deeper" / "file.txt").write_text("")
        with pytest.raises(ValueError, match=r"The 'directory' parameter of export_c must "
                           r"be a directory that can be written"):
            export_c(loop1, target, Ts=1e-3)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["deeper", "file.txt",
                                                           "file.txt", "new"]
    with pytest.raises(TypeError, match=r"The 'directory' parameter of export_c must be "
                       r"a path"):
        export_c(loop1, 42, Ts=1e-3)


def test_a_failed_write_leaves_no_file_behind(loop1, tmp_path, monkeypatch):
    # the disk fills up on the third file: none of the four is left
    import os

    real_replace, calls = os.replace, []

    def flaky_fdopen(fd, *args, **kwargs):
        calls.append(fd)
        if len(calls) == 3:
            os.close(fd)
            raise OSError(28, "No space left on device")
        return real_fdopen(fd, *args, **kwargs)

    real_fdopen = os.fdopen
    monkeypatch.setattr(os, "fdopen", flaky_fdopen)
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=r"The 'directory' parameter of export_c must be a "
                       r"directory that can be written \(No space left on device\)"):
        export_c(loop1, out, Ts=1e-3)
    assert not out.exists()
    assert real_replace is os.replace


@pytest.mark.parametrize("module", ["hysteresis_ftc.codegen._export",
                                    "hysteresis_ftc.codegen._step",
                                    "hysteresis_ftc.design._quantities"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module),
                             optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("case", [1, 3])
def test_the_c_printer_prints_a_whole_loop_as_the_numba_module_does(case, tmp_path):
    # the loop's pass (the blocks' stages in the loop's order, the names
    # renamed as for numba) printed in C: its right-hand side and outputs are
    # the "python" back end's at random states, on both sides of the failures
    from hysteresis_ftc.codegen import CompiledLoop
    from hysteresis_ftc.codegen._c import loop_source_c

    cc = need("gcc")
    loop = paper.closed_loop_case(case, lag=1e-3)
    plan = CompiledLoop(loop, "python")
    source, p = loop_source_c(plan, prefix="paper")
    (tmp_path / "loop.c").write_text(source)
    run([cc, *precision_flags("double"), "-O2", "-fPIC", "-shared", tmp_path / "loop.c",
         "-lm", "-o", tmp_path / "loop.so"])
    lib = ctypes.CDLL(str(tmp_path / "loop.so"))
    ptr = ctypes.POINTER(ctypes.c_double)
    rng = np.random.default_rng(RNG_SEED + 7)
    for t in (0.5, 2.9, 3.5, 6.5, 9.0):
        x = rng.normal(scale=0.3, size=loop.nstates)
        dx, y = np.zeros(loop.nstates), np.zeros(loop.noutputs)
        for fn, out in ((lib.paper_rhs, dx), (lib.paper_outputs, y)):
            fn(ctypes.c_double(t), x.ctypes.data_as(ptr), p.ctypes.data_as(ptr),
               out.ctypes.data_as(ptr))
        assert _close(dx, plan.rhs(t, x), 1e-13)[0]
        assert _close(y, plan.outputs(t, x), 1e-13)[0]


def test_the_refusal_is_a_parameter_error_of_the_loop():
    import pickle

    from hysteresis_ftc.errors import ParameterError

    err = NotExportableError("export_c", "controller", "has states (w)")
    assert isinstance(err, ParameterError) and err.parameter == "loop"
    assert str(err) == ("The 'loop' parameter of export_c must be a loop whose controller "
                        "is declared by equations. Got a loop whose block 'controller' has "
                        "states (w) instead.")
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.block == "controller"
    assert str(err.renamed("simulate_sampled")).startswith(
        "The 'loop' parameter of simulate_sampled")


def test_compensation_is_a_choice_checked_by_type(loop1, tmp_path):
    with pytest.raises(TypeError, match=r"The 'compensated' parameter of export_c must be "
                       r"None, True or False"):
        export_c(loop1, tmp_path / "out", Ts=1e-3, compensated="yes")
    assert _nothing_in(tmp_path / "out")
    out = export_c(loop1, tmp_path / "out", Ts=1e-3, precision="float", compensated=False)
    assert not out.compensated and "a_hat_c" not in out.header.read_text()


def test_names_a_printer_derives_do_not_clash_with_the_quantities(tmp_path):
    # a controller whose parameters are named like the locals the C printer
    # derives (the reference in double, yr0_d; an estimate one period later)
    cc = need("gcc")
    loop = _pd_loop(("yr0_d", "x1_next"))
    for precision in ("double", "float"):
        export = export_c(loop, tmp_path / precision, Ts=1e-3, precision=precision)
        run([cc, *precision_flags(precision), "-c", export.source, "-o",
             tmp_path / f"{precision}.o"])
        t, x = 0.7, [0.2, -0.1]
        _, u = export.load().step(t, x)
        want = -(40 * (0.2 - math.sin(2.1)) + 12 * (-0.1 - 3 * math.cos(2.1))) / 2
        assert u[0] == pytest.approx(want, rel=1e-12 if precision == "double" else 1e-5)


def test_the_files_are_written_as_open_writes_them_and_load_runs_what_was_exported(
        loop1, tmp_path):
    import os
    import stat

    umask = os.umask(0)
    os.umask(umask)
    out = export_c(loop1, tmp_path / "out", Ts=1e-3)
    for path in (out.header, out.source, out.cmake, out.readme):
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert sorted(p.name for p in out.directory.iterdir()) == [
        "CMakeLists.txt", "README.md", "controller.c", "controller.h"]  # no temporary left
    expected = out.load().step(0.0, [0.3, 0.0])[1]
    out.source.write_text("an edit after the export")
    np.testing.assert_array_equal(out.load().step(0.0, [0.3, 0.0])[1], expected)
