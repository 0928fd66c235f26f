"""A new part is one file: the Extending page's files, dropped into a copy of the package.

The page (``docs/user_guide/extending.rst``) shows a hysteresis model and a
failure pattern as whole modules, and a test of the model, each in a python
block captioned with its path. Here those files are written into a copy of
the package (and its tests) with nothing else edited; in that copy the
page's code runs as a reader pastes it, and the tests that hold every found
part to the package's contract (``test_contract.py``, ``test_found_parts.py``)
run on the new parts, with the page's own test. If adding a part needed
another file edited, or the page drifted from the API, this fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_docs_snippets import code_blocks, file_blocks, run_page

ROOT = Path(__file__).resolve().parents[1]
PAGE = "user_guide/extending.rst"
TEXT = (ROOT / "docs" / PAGE).read_text()
FILES = file_blocks(TEXT)

# the tests a found part runs in, and the helpers they import
TESTS = ["conftest.py", "test_contract.py", "test_found_parts.py"]


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """A copy of the package and the tests above, with the page's files added."""
    root = tmp_path_factory.mktemp("extended")
    shutil.copytree(ROOT / "hysteresis_ftc", root / "hysteresis_ftc",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (root / "tests").mkdir()
    for name in TESTS + [p.name for p in (ROOT / "tests").glob("_*.py")]:
        shutil.copy(ROOT / "tests" / name, root / "tests" / name)
    shutil.copy(ROOT / "pyproject.toml", root / "pyproject.toml")
    for path, code in FILES.items():
        target = root / path
        assert not target.exists(), f"{PAGE} shows {path}, which the package already has"
        target.write_text(code + "\n")
    return root


def in_copy(root, *args):
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *args], cwd=root, env=env, capture_output=True,
                          text=True, timeout=1800)


def test_the_page_shows_a_model_a_failure_and_a_test():
    assert set(FILES) == {"hysteresis_ftc/blocks/actuators/dead_zone.py",
                          "hysteresis_ftc/failures/bias.py", "tests/test_dead_zone.py"}


def test_the_copy_finds_the_new_parts_and_nothing_else_is_edited(package_copy):
    proc = in_copy(package_copy, "-c", (
        "import hysteresis_ftc, hysteresis_ftc.blocks as b, hysteresis_ftc.failures as f\n"
        "print(hysteresis_ftc.__file__)\n"
        "print(sorted(b.ACTUATOR_MODELS), b.dead_zone_actuator.__name__)\n"
        "print(sorted(f.KINDS), f.Bias.__name__)\n"))
    assert proc.returncode == 0, proc.stderr
    where, models, kinds = proc.stdout.splitlines()
    assert Path(where).is_relative_to(package_copy)
    assert "'dead_zone'" in models and "dead_zone_actuator" in models
    assert "'Bias'" in kinds
    # the package itself is untouched: the parts exist only in the copy
    from hysteresis_ftc import blocks, failures
    assert "dead_zone" not in blocks.ACTUATOR_MODELS and "Bias" not in failures.KINDS


def test_the_pages_code_runs_in_the_copy(package_copy):
    proc = run_page(PAGE, code_blocks(TEXT), package_copy, PYTHONPATH=str(package_copy))
    assert proc.returncode == 0, proc.stderr[-4000:]


@pytest.mark.slow
def test_the_contract_and_found_part_tests_pass_on_the_new_parts(package_copy):
    proc = in_copy(package_copy, "-m", "pytest", "-v", "-p", "no:cacheprovider",
                   "tests/test_contract.py", "tests/test_found_parts.py",
                   "tests/test_dead_zone.py", "-k", "dead_zone or Bias")
    out = proc.stdout
    assert proc.returncode == 0, out[-6000:] + proc.stderr[-2000:]
    passed = set(re.findall(r"::(\S+) PASSED", out))
    expected = {
        "test_constructs_with_defaults_and_named_signals[dead_zone_actuator]",
        "test_parameters_are_keyword_only[dead_zone_actuator]",
        "test_misspelt_keyword_is_rejected[dead_zone_actuator]",
        "test_function_documents_every_parameter[hysteresis_ftc.blocks.dead_zone_actuator]",
        "test_public_name_has_numpydoc_docstring[hysteresis_ftc.blocks.dead_zone_actuator]",
        "test_every_model_drives_the_papers_loop[dead_zone]",
        "test_every_model_is_named_in_a_study_file[dead_zone]",
        "test_every_model_is_sensed[dead_zone]",
        "test_every_failure_switches_as_it_declares[Bias]",
        "test_every_failure_has_study_names_that_round_trip[Bias]",
        "test_every_failure_in_the_loop_and_assumption_2[Bias]",
        "test_every_failure_has_a_detector_truth[Bias]",
        "test_a_step_of_the_command_against_the_exact_lag",
    }
    assert expected <= passed, sorted(expected - passed)
    assert any(name.startswith("test_rejects_bad_value_naming_the_parameter[dead_zone")
               for name in passed)
