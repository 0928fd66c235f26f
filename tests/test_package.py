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


@pytest.mark.parametrize("name", ["blocks", "failures", "gains", "iss", "systems",
                                  "studies", "sensing"])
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
