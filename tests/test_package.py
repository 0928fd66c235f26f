"""The top-level package: subpackages reachable as attributes, the heavy ones lazily."""

import subprocess
import sys

import pytest

_PROBE = """
import sys
import hysteresis_ftc as hf
loaded = sorted(m for m in sys.modules
                if m.split('.')[0] in ('pandas', 'SALib', 'filterpy', 'dask', 'joblib')
                or m.startswith(('hysteresis_ftc.studies', 'hysteresis_ftc.sensing')))
print('before:', loaded)
print('paper:', hf.studies.paper.run_case.__name__)
print('sensing:', hf.sensing.simulate_sampled.__name__)
print('dir:', 'studies' in dir(hf) and 'sensing' in dir(hf))
"""


def test_studies_and_sensing_are_attributes_loaded_when_first_used():
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    # a bare import pays for neither subpackage nor their dependencies
    assert lines[0] == "before: []"
    assert lines[1:] == ["paper: run_case", "sensing: simulate_sampled", "dir: True"]


@pytest.mark.parametrize("name", ["blocks", "cache", "cli", "codegen", "declare", "design",
                                  "errors", "failures", "fmi", "gains", "iss", "sensing",
                                  "simulation", "studies", "systems"])
def test_every_subpackage_is_an_attribute_of_the_package(name):
    import importlib

    import hysteresis_ftc as hf

    assert getattr(hf, name) is importlib.import_module(f"hysteresis_ftc.{name}")
    assert name in hf.__all__


def test_an_unknown_attribute_is_still_an_attribute_error():
    import hysteresis_ftc as hf

    with pytest.raises(AttributeError, match="module 'hysteresis_ftc' has no attribute "
                                             "'study'"):
        hf.study  # noqa: B018


_BARE = """
import sys
before = set(sys.modules)
import hysteresis_ftc
print(sorted(m for m in set(sys.modules) - before))
"""

#: What a bare ``import hysteresis_ftc`` must not load (it loads nothing
#: beyond the package itself): the package's dependencies, python-control
#: included, load when a name that needs them is first used.
HEAVY = ("sympy", "mpmath", "numba", "llvmlite", "scipy", "numpy", "control",
         "matplotlib", "pandas", "pyarrow", "sksundae", "SALib", "joblib", "dask",
         "filterpy", "cvxpy")


def test_a_bare_import_loads_none_of_the_heavy_dependencies():
    proc = subprocess.run([sys.executable, "-c", _BARE], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    loaded = eval(proc.stdout.strip().splitlines()[-1])  # a list of module names
    heavy = sorted(m for m in loaded if m.split(".")[0] in HEAVY)
    assert heavy == [], heavy
    assert [m for m in loaded if m.startswith("hysteresis_ftc")] == ["hysteresis_ftc"]


_AFTER_CONTROL = """
import sys
import control
before = set(sys.modules)
import hysteresis_ftc as hf
new = set(sys.modules) - before
print(sorted(m for m in new))
print(hf.simulate.__module__, hf.systems.__name__, hf.__version__ == hf._package_version())
"""


def test_after_control_the_package_adds_no_module_until_a_name_is_used():
    proc = subprocess.run([sys.executable, "-c", _AFTER_CONTROL], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.strip().splitlines()[-2:]
    assert eval(first) == ["hysteresis_ftc"]
    assert second == "hysteresis_ftc.simulation._simulate hysteresis_ftc.systems True"


def test_names_load_when_first_used_and_are_the_modules_own():
    import hysteresis_ftc as hf
    from hysteresis_ftc import simulate
    from hysteresis_ftc.simulation import _simulate

    assert simulate is _simulate.simulate is hf.simulate
    for name in hf.__all__:
        assert getattr(hf, name) is not None
    assert set(hf.__all__) <= set(dir(hf))


_OO_PROBE = """
import hysteresis_ftc as hf
import hysteresis_ftc.blocks, hysteresis_ftc.iss, hysteresis_ftc.sensing
import hysteresis_ftc.studies.sweep, hysteresis_ftc.cli
from hysteresis_ftc.systems import paper
loop = paper.closed_loop_case(3)
assert hf.blocks.bouc_wen_actuator.__doc__ is None  # the docstrings are gone
print(float(hf.simulate(loop, 0.05, n_points=11).outputs["y"][-1]))
"""


def test_the_package_works_without_docstrings_under_python_OO():
    # the factories write their parameters into their docstrings; with
    # python -OO there are none, and the blocks must still build and run
    proc = subprocess.run([sys.executable, "-OO", "-c", _OO_PROBE], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert abs(float(proc.stdout.strip()) - 0.3) < 0.2
