"""Fingerprints that every process agrees on, and what ``study.json`` records."""

import functools
import json
import subprocess
import sys
from pathlib import Path

import _sweep_helpers as H
import numpy as np
import pytest
import scipy

import hysteresis_ftc as hf
from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, load_study
from hysteresis_ftc.studies.sweep._provenance import callable_id, describe_value

SHORT = dict(t_final=0.2, n_points=21)


def disturbance(t):
    return 0.0


def _scaled(k):
    def d(t):
        return k * t
    return d


class Gain:
    def __init__(self, k):
        self.k = k

    def __call__(self, t):
        return self.k


# ---------------------------------------------------------------- item 4
def test_a_callable_is_named_by_module_name_and_code_never_an_address():
    ident = callable_id(disturbance)
    assert ident.startswith(f"{__name__}:disturbance@")
    assert "0x" not in ident
    assert callable_id(disturbance) == ident  # stable
    # closures of one factory differ by what they capture
    assert callable_id(_scaled(1.0)) != callable_id(_scaled(2.0))
    assert callable_id(_scaled(1.0)) == callable_id(_scaled(1.0))
    assert ":_scaled.<locals>.d@" in callable_id(_scaled(1.0))
    # objects and partials by their class or function and their values
    assert callable_id(Gain(1.0)) != callable_id(Gain(2.0))
    assert callable_id(Gain(1.0)).startswith(f"{__name__}:Gain()@")
    part = callable_id(functools.partial(_scaled, 3.0))
    assert part.startswith("functools.partial(") and "[3.0]" in part and "0x" not in part
    assert "0x" not in str(describe_value(object()))


def test_a_loop_with_a_callable_describes_it_without_an_address():
    desc = json.dumps(Loop.paper(1, d=disturbance).describe())
    assert "0x" not in desc
    assert f"{__name__}:disturbance@" in desc


_SCRIPT = """
import json, sys
from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study

def d(t):
    return 0.0{d_change}

def overshoot(response, params):
    return float(abs(response.outputs["e"]).max()){m_change}

study = Study(Loop.paper(1, d=d), OneAtATime({{"adaptation.Gamma": [5e-4, 5e-3]}}),
              t_final=0.02, n_points=5, functions=[overshoot], name="callable")
try:
    study.run(sys.argv[1], engine="serial", progress=False)
except ValueError as exc:
    print("REFUSED", exc)
    sys.exit(3)
meta = json.load(open(sys.argv[1] + "/study.json"))
print("MADE", json.dumps(meta["sessions"][-1]["runs"]))
"""


def _run_script(tmp_path, out, d_change="", m_change=""):
    script = tmp_path / "study_script.py"
    script.write_text(_SCRIPT.format(d_change=d_change, m_change=m_change))
    return subprocess.run([sys.executable, str(script), str(out)], capture_output=True,
                          text=True, timeout=300, env=H.env())


@pytest.mark.slow
def test_a_study_with_callables_resumes_in_another_process(tmp_path):
    out = tmp_path / "out"
    first = _run_script(tmp_path, out)
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip() == "MADE [[0, 1]]"
    again = _run_script(tmp_path, out)  # a new process: the same fingerprint
    assert again.returncode == 0, again.stderr
    assert again.stdout.strip() == "MADE []"
    # but not when the code of the loop's callable or of a metric changed
    changed_d = _run_script(tmp_path, out, d_change=" * t")
    assert changed_d.returncode == 3
    assert "its specification differs: loop.overrides.d: '__main__:d@" in changed_d.stdout
    changed_m = _run_script(tmp_path, out, m_change=" * 2")
    assert changed_m.returncode == 3
    assert ("the same specification with other code or solver options (functions: "
            "__main__:overshoot@") in changed_m.stdout


# --------------------------------------------------------------- item 10
def _git_head():
    root = Path(hf.__file__).resolve().parents[1]
    proc = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"],
                          capture_output=True, text=True)
    if proc.returncode or Path(proc.stdout.strip()).resolve() != root:
        return None
    return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                          capture_output=True, text=True).stdout.strip()


CALLS = []


def stop_at_third(response, params):
    CALLS.append(1)
    if len(CALLS) == 3:
        raise KeyboardInterrupt("stop")
    return 0.0


def test_study_json_records_versions_commit_seed_and_every_session(tmp_path):
    import importlib.metadata

    import control
    import numba

    design = OneAtATime({"controller.c[0]": [1.0, 2.0, 3.0, 4.0, 5.0]})
    study = Study(H.tiny_loop(), design, functions=[stop_at_third], **SHORT)
    CALLS.clear()
    with pytest.raises(KeyboardInterrupt, match="stop"):
        study.run(tmp_path, engine="serial", batch_size=1, progress=False)
    study.run(tmp_path, engine="joblib", workers=1, progress=False)
    meta = json.loads((tmp_path / "study.json").read_text())
    prov = meta["provenance"]
    assert prov["python"] == ".".join(map(str, sys.version_info[:3]))
    assert (prov["numpy"], prov["scipy"], prov["control"], prov["SALib"], prov["numba"],
            prov["hysteresis_ftc"]) == (np.__version__, scipy.__version__,
                                        control.__version__, importlib.metadata.version("SALib"),
                                        numba.__version__, hf.__version__)
    assert prov["git_commit"] == _git_head()
    assert meta["seed"] is None  # a one-at-a-time design draws nothing
    sessions = meta["sessions"]
    assert [s["engine"]["engine"] for s in sessions] == ["serial", "joblib"]
    assert [s["runs"] for s in sessions] == [[[0, 1]], [[2, 4]]]
    assert all(s["provenance"] == prov and s["host"] for s in sessions)
    assert sessions[-1]["status"] == "complete" and "finished" in sessions[-1]


def test_the_seed_a_sampling_design_used_is_recorded_when_defaulted(tmp_path):
    spec = {"study": {"name": "s", "design": "sobol"},
            "loop": {"factory": "_sweep_helpers:tiny_loop"},
            "simulation": {"t_final": 0.05, "n_points": 6},
            "design": {"n": 2},
            "parameters": {"controller.c[0]": {"low": 1.0, "high": 2.0}}}
    study = load_study(spec)
    assert "seed" not in study.spec()["design"]  # not written in the file ...
    study.run(tmp_path, engine="serial", progress=False)
    assert json.loads((tmp_path / "study.json").read_text())["seed"] == 0  # ... but used


# --------------------------------------------------------------- item 14
def test_a_run_of_case_3_is_labelled_paper_case3():
    study = Study(Loop.paper(1), OneAtATime({"case": [3, 2]}), t_final=0.05, n_points=11,
                  solver={"state_bound": 1e-3})  # every run fails at once
    table = study.run(engine="serial", progress=False).table
    assert list(table["status"]) == ["failed", "failed"]
    assert table["message"][0].startswith("Simulation of paper_case3 stopped at t = ")
    assert table["message"][1].startswith("Simulation of paper_case2 stopped at t = ")


# ------------------------------------------------- issue 23, item 7: git's locks
def _checkout(tmp_path):
    """A git checkout holding a package ``pkg`` whose file is newer than the index:
    ``git status`` then refreshes the index, and writes it back when it may lock."""
    import os
    import shutil

    from _required import missing

    if shutil.which("git") is None:  # pragma: no cover - git is in every image we use
        missing("git is not installed")
    root = tmp_path / "checkout"
    (root / "pkg").mkdir(parents=True)
    (root / "pkg" / "mod.py").write_text("x = 1\n")
    env = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(tmp_path), "PATH": os.environ["PATH"]}
    for args in (["init", "-q"], ["add", "."], ["commit", "-qm", "first"]):
        subprocess.run(["git", "-C", str(root), *args], check=True, env=env,
                       capture_output=True)
    index = root / ".git" / "index"
    later = index.stat().st_mtime_ns + 5 * 10**9  # same content, a newer stat: stale entry
    os.utime(root / "pkg" / "mod.py", ns=(later, later))
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    return root, head


def _index(root):
    import hashlib

    index = root / ".git" / "index"
    st = index.stat()
    return st.st_ino, st.st_mtime_ns, hashlib.sha256(index.read_bytes()).hexdigest()


def test_a_plain_git_status_rewrites_the_index_of_such_a_checkout(tmp_path):
    # what the next test guards against happens: the check below can fail
    root, _ = _checkout(tmp_path)
    before = _index(root)
    subprocess.run(["git", "-C", str(root), "status", "--porcelain"], check=True,
                   capture_output=True)
    assert _index(root) != before


def test_provenance_reads_git_without_writing_or_locking_the_index(tmp_path):
    from hysteresis_ftc.studies.sweep._provenance import git_commit

    root, head = _checkout(tmp_path)
    before = _index(root)
    assert git_commit(root / "pkg") == (head, False)
    assert _index(root) == before  # not refreshed: git's index lock was never taken
    assert not (root / ".git" / "index.lock").exists()
    # a user's git holding the lock at that moment: provenance is read all the same,
    # and the user's lock is left as it is (their commit then succeeds)
    lock = root / ".git" / "index.lock"
    lock.write_bytes(b"held by the user's git")
    assert git_commit(root / "pkg") == (head, False)
    assert lock.read_bytes() == b"held by the user's git"
    (root / "pkg" / "mod.py").write_text("x = 2\n")
    assert git_commit(root / "pkg") == (head, True)  # a change is seen without the index
