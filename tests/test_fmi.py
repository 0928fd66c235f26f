"""FMUs: the loop and its controller exported, and an FMU brought back as a plant.

Every exported FMU passes fmpy's validator; fmpy's own CVODE integrates the
exported Case 3 loop to ``hf.simulate``'s output; the controller FMU, run by
a master written here around the continuous plant, gives
``simulate_sampled``'s trajectory; the paper's plant exported and brought
back with ``fmu_block`` gives the paper's loop. Each FMU's binary is built
once per session (``fmus``), and once per source in the cache.
"""

from __future__ import annotations

import os
import zipfile

import numpy as np
import pytest
from _c_tools import need, run
from _required import missing
from scipy.integrate import solve_ivp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.codegen import NotExportableError, export_c
from hysteresis_ftc.declare import block_info
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.fmi import export_fmu
from hysteresis_ftc.sensing import actuated_plant, flat_process, simulate_sampled
from hysteresis_ftc.systems import closed_loop, paper


def _fmpy():
    """fmpy, the ``fmi`` extra: under CI a missing one fails, elsewhere it skips."""
    try:
        import fmpy
        import fmpy.validation  # noqa: F401
    except ImportError:
        missing("fmpy is not installed (the fmi extra: pip install -e '.[test,fmi]')")
    return fmpy


LAG, TS = 1e-3, 1e-3
#: Case 3's failures early (the stuck actuator at 0.1 s, the partial loss at
#: 0.2 s: sampling instants), for the sampled-data runs, which cost a period each.
EARLY = [PartialLoss(at=0.2, rho=0.4), Stuck(at=0.1, value=40.0)]


def _backlash_loop():
    acts = [blocks.backlash_like_actuator(name=f"actuator{j}", **blocks.actuators.EXAMPLES[
        "backlash_like"]) for j in (1, 2)]
    return paper.closed_loop_case(3, actuators=acts)


def _paper_plant():
    return blocks.plant(paper.model(), **paper.TRUTH, x0=paper.PARAMETERS["x0"])


#: The FMUs of the tests: name -> (what is exported, export_fmu's keywords).
EXPORTS = {
    "case1": (lambda: paper.closed_loop_case(1), {}),
    "case2": (lambda: paper.closed_loop_case(2), {}),
    "case3": (lambda: paper.closed_loop_case(3), {}),
    "backlash": (_backlash_loop, {}),
    "controller": (lambda: paper.closed_loop_case(3, lag=LAG, failures=EARLY),
                   {"kind": "co-simulation", "Ts": TS}),
    "paper_plant": (_paper_plant, {}),
}


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """Every FMU of :data:`EXPORTS`, exported once (``{name: FMUExport}``)."""
    _fmpy()
    need("cc")
    directory = tmp_path_factory.mktemp("fmus")
    return {name: export_fmu(make(), directory / f"{name}.fmu", **kw)
            for name, (make, kw) in EXPORTS.items()}


def _relative(got, want):
    """``max |got - want| / max |want|``."""
    return float(np.max(np.abs(got - want)) / max(np.max(np.abs(want)), 1e-300))


# -- the exported FMUs ------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(EXPORTS))
def test_fmpy_s_validator_finds_no_problem(fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[name].path)) == []


@pytest.mark.parametrize("name", sorted(EXPORTS))
def test_an_fmu_carries_its_sources_and_a_binary_for_this_platform(fmus, name):
    out = fmus[name]
    with zipfile.ZipFile(out.path) as zf:
        files = set(zf.namelist())
    assert {"modelDescription.xml", "sources/fmu.c", "sources/fmi2Functions.h",
            f"binaries/{out.platform}/{out.identifier}.so"} <= files
    if out.kind == "co-simulation":
        assert {"sources/controller.h", "sources/controller.c"} <= files


def test_the_loop_s_variables_are_named_after_its_states_outputs_and_parameters(fmus):
    out, loop = fmus["case3"], paper.closed_loop_case(3)
    assert out.states == list(loop.state_labels)
    assert list(out.outputs) == out.names("output") == list(loop.output_labels)
    params = {v.name: v for v in out.variables if v.causality == "parameter"}
    assert params["controller.c1"].start == 60.0
    assert params["actuator1.chi1"].variability == "tunable"
    # the failure instants schedule the time events: fixed
    assert params["failure2.start[0]"].start == 3.0
    assert params["failure2.start[0]"].variability == "fixed"
    assert params["failure2.u_k[0]"].start == 40.0
    # the controller's copy of Gamma follows the update law's: one variable
    assert "controller.Gamma_11" not in params and "adaptation.Gamma[0,0]" in params
    assert out.events == (3.0, 6.0)


def test_fmpy_s_cvode_gives_the_case_3_loop_s_output(fmus):
    # fmpy's own CVODE on the exported C, against hf.simulate (CVODE on the
    # numba right-hand side, or LSODA), both far tighter than the 1e-5 asked
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmus["case3"].path), stop_time=10.0, output_interval=0.01,
                       relative_tolerance=1e-8, output=["y", "u[0]", "u[1]"])
    ref = hf.simulate(paper.closed_loop_case(3), 10.0, n_points=1001, rtol=1e-10,
                      atol=1e-12, max_steps=500_000)
    t = res["time"]
    keep = np.r_[True, np.diff(t) > 0]  # an event's instant is recorded twice
    assert np.allclose(t[keep], ref.time, atol=1e-12)
    error = np.max(np.abs(res["y"][keep] - ref.outputs["y"]))
    print(f"\nCase 3 over 10 s: max |y_fmpy - y_hf| = {error:.1e}")
    assert error < 1e-5
    assert _relative(res["u[1]"][keep], ref.outputs["u[1]"]) < 1e-4  # stuck at 40 from 3 s


def test_parameters_set_before_initialisation_move_the_failure_and_its_value(fmus):
    # the stuck actuator from 2 s at 20 instead of 3 s at 40, and Gamma
    # retuned: the FMU schedules its events from the parameters
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmus["case3"].path), stop_time=4.0, output_interval=0.01,
                       relative_tolerance=1e-8, output=["y", "u[1]", "a_hat[0]"],
                       start_values={"failure2.start[0]": 2.0, "failure2.u_k[0]": 20.0,
                                     "adaptation.Gamma[0,0]": 0.05})
    loop = paper.closed_loop_case(3, Gamma=0.05, failures=[PartialLoss(at=6.0, rho=0.4),
                                                          Stuck(at=2.0, value=20.0)])
    ref = hf.simulate(loop, 4.0, n_points=401, rtol=1e-10, atol=1e-12, max_steps=500_000)
    keep = np.r_[True, np.diff(res["time"]) > 0]
    assert np.max(np.abs(res["y"][keep] - ref.outputs["y"])) < 1e-5
    assert _relative(res["a_hat[0]"][keep], ref.outputs["a_hat[0]"]) < 1e-5
    np.testing.assert_allclose(res["u[1]"][keep][201:], 20.0)


# -- the controller FMU -------------------------------------------------------------

class _Controller:
    """The controller FMU through fmpy's Co-Simulation interface."""

    def __init__(self, out):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(out.path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(out.path)),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="controller")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t, h, x):
        self.fmu.setReal([self.vr["x[0]"], self.vr["x[1]"]], list(x))
        self.fmu.doStep(t, h)

    def get(self, *names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))


def test_the_controller_fmu_in_a_loop_with_the_plant_gives_simulate_sampled_s(fmus):
    # a master written here: at each sampling instant the plant's state into
    # the FMU, one communication step of Ts, its command held over the period
    # on the continuous plant (the loop's lags, actuators, switches, plant)
    loop = EXPORTS["controller"][0]()
    tol = dict(rtol=1e-10, atol=1e-12)
    ref = simulate_sampled(loop, 0.3, Ts=TS, **tol)
    process = flat_process(actuated_plant(loop))
    ctrl = _Controller(fmus["controller"])
    x = hf.initial_state(actuated_plant(loop))
    n = ref.time.size
    y, uc, est = np.zeros(n), np.zeros((2, n)), np.zeros((4, n))
    for k, t in enumerate(ref.time):
        out = process.outfcn(t, x, np.zeros(2), {})
        y[k] = out[process.output_labels.index("y")]
        ctrl.step(t, TS, x[:2])
        uc[:, k] = ctrl.get("uc[0]", "uc[1]")
        est[:, k] = ctrl.get("a_hat[0]", "k_hat[0]", "k_hat[1]", "k_hat[2]")
        if k + 1 < n:
            held = uc[:, k].copy()
            sol = solve_ivp(lambda s, z, u=held: process.updfcn(s, z, u, {}), (t, t + TS), x,
                            method="RK45", **tol)
            x = sol.y[:, -1]
    errors = {"y": _relative(y, ref.outputs["y"]),
              "uc[0]": _relative(uc[0], ref.outputs["uc[0]"]),
              "uc[1]": _relative(uc[1], ref.outputs["uc[1]"]),
              # the FMU's estimates are those after the step: the recorded ones
              # at the next instant
              "a_hat[0]": _relative(est[0, :-1], ref.outputs["a_hat[0]"][1:]),
              "k_hat[0]": _relative(est[1, :-1], ref.outputs["k_hat[0]"][1:])}
    print(f"\ncontroller FMU against simulate_sampled: {max(errors.values()):.1e}")
    assert max(errors.values()) < 1e-6, errors
    np.testing.assert_allclose(ref.outputs["u[1]"][ref.time >= 0.1], 40.0)  # the failure


def test_a_communication_step_takes_every_sampling_instant_it_crosses(fmus):
    # against the exported step itself: a host step of 5 Ts takes five steps
    # from the inputs it set, a host step of Ts / 2 one step every other call
    loop = EXPORTS["controller"][0]()
    compiled = export_c(loop, fmus["controller"].path.parent / "step", Ts=TS).load()
    x = [0.3, 0.1]
    for k in range(5):
        _, u = compiled.step(k * TS, x)
    ctrl = _Controller(fmus["controller"])
    ctrl.step(0.0, 5 * TS, x)
    np.testing.assert_array_equal(ctrl.get("uc[0]", "uc[1]"), u)
    np.testing.assert_array_equal(ctrl.get("a_hat[0]"), compiled.estimates()[0])
    half = _Controller(fmus["controller"])
    commands = []
    for k in range(4):
        half.step(k * TS / 2, TS / 2, x)
        commands.append(half.get("uc[0]")[0])
    assert commands[0] == commands[1] != commands[2] == commands[3]


# -- FMUs as blocks -------------------------------------------------------------------

def test_the_paper_s_plant_brought_back_as_an_fmu_gives_the_paper_s_loop(fmus):
    plant = blocks.fmu_block(fmus["paper_plant"].path)
    assert plant.input_labels == ["u[0]", "u[1]"]
    # the plant's own order of outputs (the model structure's)
    assert plant.output_labels == _paper_plant().output_labels == list(
        fmus["paper_plant"].outputs)
    reads = {plant.output_labels[o]: st.inputs for st in block_info(plant).kernel.stages
             for o in st.outputs}
    # x and y are read before the command, x_dot after it: no algebraic loop
    assert reads["x[0]"] == reads["x[1]"] == reads["y"] == () and reads["x_dot[1]"] == (0, 1)
    loop = paper.closed_loop_case(3, plant=plant)
    original = paper.closed_loop_case(3)
    assert loop.state_labels == original.state_labels
    options = dict(rtol=1e-8, atol=1e-10, backend="python", jacobian=False,
                   driver="input_output_response", max_steps=200_000)
    got, want = hf.simulate(loop, 10.0, **options), hf.simulate(original, 10.0, **options)
    errors = {s: _relative(got.outputs[s], want.outputs[s])
              for s in ("y", "x[1]", "u[0]", "u[1]", "a_hat[0]", "k_hat[0]", "k_hat[2]")}
    print(f"\nround trip of the plant, Case 3 over 10 s: {max(errors.values()):.1e}")
    assert max(errors.values()) < 1e-6, errors


def test_the_plant_s_fmu_in_a_sampled_data_loop_gives_the_paper_s_plant_s(fmus):
    # simulate_sampled takes the FMU's block where a plant block is: the
    # digital controller of Case 3 (its failures early) around the FMU
    make = EXPORTS["controller"][0]
    loop = paper.closed_loop_case(3, lag=LAG, failures=EARLY,
                                  plant=blocks.fmu_block(fmus["paper_plant"].path))
    tol = dict(rtol=1e-10, atol=1e-12)
    got, want = simulate_sampled(loop, 0.3, Ts=TS, **tol), simulate_sampled(make(), 0.3,
                                                                            Ts=TS, **tol)
    errors = {s: _relative(got.outputs[s], want.outputs[s])
              for s in ("y", "x[1]", "u[0]", "u[1]", "a_hat[0]")}
    assert max(errors.values()) < 1e-6, errors


def test_an_exported_loop_is_a_block_simulate_runs_across_its_events(fmus):
    block = blocks.fmu_block(fmus["case3"].path, name="case3")
    assert block_info(block).events == (3.0, 6.0)
    assert block.ninputs == 0 and block.state_labels == fmus["case3"].states
    got = hf.simulate(block, 6.5, n_points=651, rtol=1e-8, atol=1e-10)
    want = hf.simulate(paper.closed_loop_case(3), 6.5, n_points=651, rtol=1e-10,
                       atol=1e-12, max_steps=500_000)
    assert np.max(np.abs(got.outputs["y"] - want.outputs["y"])) < 1e-5
    # the block's parameters by name: the stuck value
    stuck = blocks.fmu_block(fmus["case3"].path, name="case3",
                             parameters={"failure2.u_k[0]": 20.0})
    resp = hf.simulate(stuck, 3.5, n_points=351, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(resp.outputs["u[1]"][300:], 20.0)


# -- bad input ------------------------------------------------------------------------

def _directory_named(factory, name):
    folder = factory.mktemp("taken") / name
    folder.mkdir()
    return folder


def test_export_fmu_refuses_bad_arguments_naming_them(fmus, tmp_path, tmp_path_factory):
    loop = paper.closed_loop_case(1)
    with pytest.raises(ValueError, match=r"The 'path' parameter of export_fmu must be a "
                       r"file in a directory that can be written \(.*does not exist\)"):
        export_fmu(loop, tmp_path / "missing" / "loop.fmu")
    with pytest.raises(ValueError, match=r"a file in a directory that can be written "
                       r"\(.*is not a directory\)"):
        export_fmu(loop, __file__ + "/loop.fmu")  # under a file
    with pytest.raises(ValueError, match=r"must be a file, not a directory"):
        export_fmu(loop, _directory_named(tmp_path_factory, "loop.fmu"))
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(ValueError, match=r"cannot be written"):
            export_fmu(loop, locked / "loop.fmu")
    with pytest.raises(ValueError, match=r"The 'path' parameter of export_fmu must be a "
                       r"path ending in '.fmu'"):
        export_fmu(loop, tmp_path / "loop.zip")
    with pytest.raises(ValueError, match=r"whose stem is a C identifier"):
        export_fmu(loop, tmp_path / "my-loop.fmu")
    with pytest.raises(ValueError, match=r"The 'kind' parameter of export_fmu must be one "
                       r"of \['model-exchange', 'co-simulation'\]"):
        export_fmu(loop, tmp_path / "loop.fmu", kind="me")
    with pytest.raises(ValueError, match=r"The 'fmi_version' parameter of export_fmu must "
                       r"be one of \['2.0'\]"):
        export_fmu(loop, tmp_path / "loop.fmu", fmi_version="3.0")
    with pytest.raises(ValueError, match=r"The 'Ts' parameter of export_fmu must be the "
                       r"sample period"):
        export_fmu(loop, tmp_path / "loop.fmu", kind="co-simulation")
    with pytest.raises(ValueError, match=r"The 'Ts' parameter of export_fmu must be None "
                       r"with kind='model-exchange'"):
        export_fmu(loop, tmp_path / "loop.fmu", Ts=1e-3)
    with pytest.raises(TypeError, match=r"The 'system' parameter of export_fmu must be a "
                       r"control.NonlinearIOSystem"):
        export_fmu("loop", tmp_path / "loop.fmu")
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_export_fmu_refuses_a_memory_block_saying_why(tmp_path):
    acts = [blocks.prandtl_ishlinskii_actuator(
        name=f"actuator{j}", **blocks.actuators.EXAMPLES["prandtl_ishlinskii"]) for j in (1, 2)]
    loop = paper.closed_loop_case(1, actuators=acts, lag=LAG)
    with pytest.raises(NotExportableError, match=r"block 'actuator1' has a memory \(the "
                       r"plays of a Prandtl-Ishlinskii model\).*state events"):
        export_fmu(loop, tmp_path / "pi.fmu")
    assert not (tmp_path / "pi.fmu").exists()


def test_export_fmu_refuses_a_block_without_equations(tmp_path):
    loop = paper.closed_loop_case(1, eta=lambda t, x: 0.0)
    with pytest.raises(NotExportableError, match=r"block 'plant' has no symbolic form"):
        export_fmu(loop, tmp_path / "loop.fmu")


def test_an_existing_fmu_is_replaced_whole(fmus, tmp_path):
    target = tmp_path / "loop.fmu"
    target.write_bytes(b"old")
    with pytest.raises(NotExportableError, match=r"block 'plant' has no symbolic form"):
        export_fmu(paper.closed_loop_case(1, eta=lambda t, x: 0.0), target)
    assert target.read_bytes() == b"old"
    export_fmu(paper.closed_loop_case(1), target)
    assert zipfile.is_zipfile(target)
    assert [p.name for p in tmp_path.iterdir()] == ["loop.fmu"]  # no temporary left


def _with_description(fmus, tmp_path, edit):
    """The plant FMU with its model description edited by ``edit``."""
    src, target = fmus["paper_plant"].path, tmp_path / "edited.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return target


def test_fmu_block_refuses_what_it_cannot_load_naming_it(fmus, tmp_path):
    text = tmp_path / "notes.fmu"
    text.write_text("not an FMU")
    with pytest.raises(ValueError, match=r"The 'path' parameter of fmu_block must be an "
                       r"FMU file \(a zip archive holding a modelDescription.xml\)"):
        blocks.fmu_block(text)
    with pytest.raises(ValueError, match=r"must be an FMU file"):
        blocks.fmu_block(tmp_path / "absent.fmu")
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no description")
    with pytest.raises(ValueError, match=r"a zip archive without one"):
        blocks.fmu_block(empty)
    with pytest.raises(ValueError, match=r"The 'path' parameter of fmu_block must be a "
                       r"Model Exchange FMU .* a Co-Simulation FMU only"):
        blocks.fmu_block(fmus["controller"].path)
    fmi3 = _with_description(fmus, tmp_path, lambda s: s.replace('fmiVersion="2.0"',
                                                                   'fmiVersion="3.0"'))
    with pytest.raises(ValueError, match=r"must be an FMI 2.0 FMU.*FMI version 3.0"):
        blocks.fmu_block(fmi3)
    with pytest.raises(ValueError, match=r"The 'parameters' parameter of fmu_block must be "
                       r"a dict whose keys are parameters of the FMU \(plant.a\[0\], "
                       r"plant.b\[0\], plant.b\[1\]; unknown: \['plant.q'\]\)"):
        blocks.fmu_block(fmus["paper_plant"].path, parameters={"plant.q": 1.0})
    with pytest.raises(ValueError, match=r"The \"parameters\['plant.a\[0\]'\]\" parameter of "
                       r"fmu_block must be a finite float"):
        blocks.fmu_block(fmus["paper_plant"].path, parameters={"plant.a[0]": np.nan})
    with pytest.raises(TypeError, match=r"The 'path' parameter of fmu_block must be a path"):
        blocks.fmu_block(3)


def test_fmu_block_refuses_an_fmu_with_state_events(fmus, tmp_path):
    edited = _with_description(fmus, tmp_path, lambda s: s.replace(
        'numberOfEventIndicators="0"', 'numberOfEventIndicators="2"'))
    with pytest.raises(ValueError, match=r"must be an FMU without state events.*with 2 "
                       r"event indicators"):
        blocks.fmu_block(edited)


def test_closed_loop_refuses_a_plant_without_the_plant_s_ports(fmus):
    loop_fmu = blocks.fmu_block(fmus["case1"].path, name="plant")
    with pytest.raises(ValueError, match=r"The 'plant' parameter of closed_loop must be a "
                       r"block with the plant's ports: inputs exactly \['u\[0\]', "
                       r"'u\[1\]'\] .*missing outputs: \['x_dot\[0\]', 'x_dot\[1\]'\]"):
        closed_loop(paper.model(), plant=loop_fmu)
    plant = blocks.fmu_block(fmus["paper_plant"].path)
    with pytest.raises(ValueError, match=r"The 'a' parameter of closed_loop must be None "
                       r"with a plant block"):
        closed_loop(paper.model(), plant=plant, a=[2.0])
    with pytest.raises(ValueError, match=r"must be a block named 'plant'"):
        closed_loop(paper.model(), plant=blocks.fmu_block(fmus["paper_plant"].path,
                                                          name="truth"))


def test_the_sources_build_warning_free_with_clang(fmus, tmp_path):
    cc = need("clang")
    from hysteresis_ftc.fmi import fmi_headers

    for name in ("case3", "controller"):
        with zipfile.ZipFile(fmus[name].path) as zf:
            zf.extractall(tmp_path / name)
        sources = sorted((tmp_path / name / "sources").glob("*.c"))
        run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fPIC",
             "-shared", f"-I{fmi_headers()}", *sources, "-lm", "-o",
             tmp_path / f"{name}.so"])


@pytest.mark.slow
def test_an_fmu_rebuilt_from_its_sources_by_fmpy_runs_the_same(fmus, tmp_path):
    # what the FMI page tells a user on another platform: fmpy's build (CMake)
    # from the FMU's sources/, here on this one
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary

    need("cmake")
    unzipped = tmp_path / "case1"
    with zipfile.ZipFile(fmus["case1"].path) as zf:
        zf.extractall(unzipped)
    library = unzipped / "binaries" / fmus["case1"].platform / "case1.so"
    built = library.read_bytes()
    library.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, tmp_path / "build")
    assert library.exists() and library.read_bytes() != built
    res = simulate_fmu(str(unzipped), stop_time=1.0, output_interval=0.1, output=["y"])
    ref = simulate_fmu(str(fmus["case1"].path), stop_time=1.0, output_interval=0.1,
                       output=["y"])
    np.testing.assert_allclose(res["y"], ref["y"], rtol=1e-12, atol=1e-14)
