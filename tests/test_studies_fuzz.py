"""Study files and ``simulate``'s keywords, fuzzed: one clear line or a run, never a traceback.

A seeded mutator (:class:`Mutator`, ``random.Random(2023)``: the same
mutations in every run) changes valid study files -- a value of the wrong
type, a huge, negative or non-finite number, an unknown or missing key or
table, another encoding, a byte-order mark, broken TOML -- and each
mutation goes through the command line in-process
(``hysteresis_ftc.cli.main``) on a one-state loop with a short horizon. Each
must end in one of three ways, with its first output within
:data:`FIRST_OUTPUT` seconds and without a traceback:

* exit 2 with one line on stderr, ``hysteresis-ftc sweep: error: ...``;
* exit 0, having run (stderr empty but for one-line notes);
* exit 1 with one line saying that every run failed, and why.

``simulate``'s keywords get the same treatment: each call returns, stops
with a :class:`~hysteresis_ftc.SimulationError`, or raises a ``TypeError``
or ``ValueError`` naming the keyword.
"""

import contextlib
import io
import json
import math
import random
import re
import time
import tomllib

import _sweep_helpers as H
import pytest

import hysteresis_ftc as hf
from hysteresis_ftc.cli import main

#: Seconds a mutation may take before its first line (the machine is shared
#: and slow; a study file is read in milliseconds, a tiny study runs in < 1 s).
FIRST_OUTPUT = 10.0
N_MUTATIONS = 400

_TINY = {
    "study": {"name": "fuzz", "design": "oat", "outputs": ["ise", "max_abs_e_final"]},
    "loop": {"factory": "_sweep_helpers:tiny_loop", "set": {"plant.a[0]": 0.5}},
    "simulation": {"t_final": 0.02, "n_points": 6, "rtol": 1e-6},
    "metrics": {"window": 0.01, "recovery_tol": 0.05},
    "parameters": {"controller.c[0]": [1.5, 2.5]},
    "engine": {"name": "serial", "batch_size": 1},
}
_GRID = {
    "study": {"name": "fuzz-grid", "design": "grid", "description": "two by one"},
    "loop": {"factory": "_sweep_helpers:tiny_loop", "set": {"gain.g": 1.5}},
    "simulation": {"t_final": 0.02, "n_points": 6, "max_steps": 5000},
    "parameters": {"controller.c[0]": {"low": 1.0, "high": 2.0, "num": 2},
                   "adaptation.Gamma": [1.0]},
}
_MORRIS = {
    "study": {"name": "fuzz-morris", "design": "morris", "outputs": ["ise"]},
    "loop": {"factory": "_sweep_helpers:tiny_loop"},
    "simulation": {"t_final": 0.02, "n_points": 6},
    "design": {"trajectories": 2, "levels": 4, "seed": 3, "num_resamples": 10},
    "parameters": {"controller.c[0]": {"low": 1.0, "high": 2.0},
                   "plant.a[0]": [0.2, 0.8]},
}
_LOCAL = {
    "study": {"name": "fuzz-local", "design": "local", "outputs": ["ise"]},
    "loop": {"factory": "_sweep_helpers:tiny_loop"},
    "simulation": {"t_final": 0.02, "n_points": 6},
    "design": {"rel_step": 0.01},
    "parameters": {"controller.c[0]": "loop"},
}
#: Every base is the one-state loop of the tests, whose compiled code is made once
#: (a mutation that is a new loop structure, whose code numba compiles for tens of
#: seconds, is refused: an unknown key, a factory's gain); see the warm-up below.
BASES = [_TINY, _GRID, _MORRIS, _LOCAL]

#: Values a mutation puts in place of another: every kind TOML has, and
#: numbers that are huge, negative, zero, tiny or not finite.
WEIRD = ["", "x", "é", "module:function", "RK4", "loop", True, False, 0, 1, 2, -1, -7,
         10**18, 2**63 - 1, -(2**63), 0.0, -0.0, 0.5, -1e-9, 1e-300, 1e300, math.nan,
         math.inf, -math.inf, [], [1, "a"], [[1.0]], {}, {"low": 1.0}, {"name": "x"},
         ["ise"] * 3, "a" * 5000]
#: Values that are near-misses of what the keys take: names of other designs,
#: solvers and gains, tables of the right shape with a value out of its domain.
NEAR = ["grid", "sobol", "morris", "fast", "local", "LSODA", "cvode", "constant",
        "polynomial", "bounded", "_sweep_helpers:nothing", "_sweep_helpers:tiny_loop",
        {"name": "polynomial", "p": -1}, {"name": "constant", "k": 0}, {"name": "bounded"},
        {"kind": "Drifting", "rho": "0.5 +"}, {"model": ["bouc_wen"]}, {"model": "bouc_wen"},
        [{"kind": "Stuck", "at": 0.01, "value": 1.0}, "none"], ["none", "none"],
        {"low": 2.0, "high": 1.0, "num": 3}, {"low": 1.0, "high": 2.0, "num": 10**12},
        {"low": -1.0, "high": 1.0, "num": 2, "scale": "log"}, {"low": 0.5, "high": 1.5}]


def _key(k):
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _value(v):
    """``v`` as TOML (a writer of our own: the standard library only reads TOML)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def toml(data):
    """A study file's text from a dict of tables (scalars at the top level first)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{_key(name)}]")
            lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def test_the_writer_writes_what_tomllib_reads():
    for base in BASES:
        assert tomllib.loads(toml(base)) == base


class Mutator:
    """Seeded mutations of a valid study file: ``(what, bytes)``."""

    def __init__(self, seed):
        self.rng = random.Random(seed)

    def _leaves(self, node, path=()):
        """Every ``(container, key, path)`` of ``node``, tables included."""
        out = []
        for key, child in node.items():
            out.append((node, key, (*path, key)))
            if isinstance(child, dict):
                out += self._leaves(child, (*path, key))
        return out

    def _number_near(self, v):
        """A number for a key that holds ``v``: its opposite, zero, far larger, not finite."""
        big = v * 10**12 if isinstance(v, int) else v * 1e12
        return self.rng.choice([0, -v, big, -1, 1e300, math.nan, math.inf, 10**18, 1.5])

    def mutate(self, base):
        data = json.loads(json.dumps(base))
        kind = self.rng.choice(["value", "value", "value", "value", "delete", "add",
                                "rename", "table", "text", "bytes"])
        if kind in ("text", "bytes"):
            return self._raw(kind, toml(data))
        node, key, path = self.rng.choice(self._leaves(data))
        where = ".".join(map(str, path))
        old = node[key]
        if kind == "value":
            if isinstance(old, (int, float)) and not isinstance(old, bool) \
                    and self.rng.random() < 0.5:
                node[key] = self._number_near(old)
            else:
                node[key] = self.rng.choice(WEIRD if self.rng.random() < 0.5 else NEAR)
            what = f"{where} = {_value(node[key])[:40]}"
        elif kind == "delete":
            del node[key]
            what = f"no {where}"
        elif kind == "add":
            name = self.rng.choice(["colour", "n", "seed", "gain", "t_final", "x y", "é"])
            target = old if isinstance(old, dict) else node
            target[name] = self.rng.choice(WEIRD + NEAR)
            what = f"added {name} beside {where}"
        elif kind == "rename":
            node[key + self.rng.choice(["s", "_", "X"])] = node.pop(key)
            what = f"renamed {where}"
        else:
            table = self.rng.choice(list(data))
            if self.rng.random() < 0.5:
                del data[table]
                what = f"no [{table}]"
            else:
                data[table] = self.rng.choice(WEIRD)
                what = f"[{table}] = {_value(data[table])[:40]}"
        try:
            text = toml(data)
        except TypeError:
            return self.mutate(base)
        return what, text.encode()

    def _raw(self, kind, text):
        rng = self.rng
        if kind == "bytes":
            choice = rng.choice(["latin-1", "utf-16", "utf-32", "bom", "nul", "invalid",
                                 "empty", "binary"])
            if choice == "latin-1":
                return choice, text.replace('"fuzz', '"fuzzé').encode("latin-1")
            if choice in ("utf-16", "utf-32"):
                return choice, text.encode(choice)
            if choice == "bom":
                return choice, b"\xef\xbb\xbf" + text.encode()
            if choice == "nul":
                at = rng.randrange(len(text))
                return choice, (text[:at] + "\0" + text[at:]).encode()
            if choice == "invalid":
                raw = bytearray(text.encode())
                raw[rng.randrange(len(raw))] = rng.choice([0xff, 0xc3, 0x80, 0xfe])
                return choice, bytes(raw)
            if choice == "empty":
                return choice, b""
            return choice, bytes(rng.randrange(256) for _ in range(200))
        choice = rng.choice(["drop", "insert", "truncate", "duplicate", "nest", "long"])
        at = rng.randrange(len(text))
        if choice == "drop":
            text = text[:at] + text[at + 1:]
        elif choice == "insert":
            text = text[:at] + rng.choice(["[", "]", '"', "=", "\n", "{", ",", "'''"]) \
                + text[at:]
        elif choice == "truncate":
            text = text[:at]
        elif choice == "duplicate":
            lines = text.splitlines(keepends=True)
            k = rng.randrange(len(lines))
            text = "".join(lines[:k + 1] + lines[k:])
        elif choice == "nest":
            text = text.replace("[1.5, 2.5]", "[" * 3000 + "1.0" + "]" * 3000)
        else:
            text = text.replace('name = "fuzz', 'name = "fuzz' + "z" * 100_000)
        return f"text: {choice} at {at}", text.encode()


class _Clock(io.StringIO):
    """A stream that notes when it is first written to."""

    def __init__(self, start):
        super().__init__()
        self.start, self.first = start, None

    def write(self, text):
        if self.first is None and text:
            self.first = time.monotonic() - self.start
        return super().write(text)


def _run(path, out):
    start = time.monotonic()
    stdout, stderr = _Clock(start), _Clock(start)
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["sweep", str(path), "--out", str(out), "--engine", "serial",
                     "--no-progress", "--no-plot"])
    firsts = [t for t in (stdout.first, stderr.first) if t is not None]
    return code, stdout.getvalue(), stderr.getvalue(), min(firsts, default=None)


@pytest.mark.slow
def test_fuzzed_study_files_are_refused_in_one_line_or_run(tmp_path):
    for k, base in enumerate(BASES):  # the bases run, and their code is compiled, first
        path = tmp_path / f"base{k}.toml"
        path.write_text(toml(base))
        code, out, err, _ = _run(path, tmp_path / f"base{k}")
        assert code == 0 and " runs, 0 not ok" in out, err
    mutator = Mutator(2023)
    outcomes = {0: 0, 1: 0, 2: 0}
    started = time.monotonic()
    for k in range(N_MUTATIONS):
        base = BASES[k % len(BASES)]
        what, raw = mutator.mutate(base)
        path = tmp_path / f"m{k:03d}.toml"
        path.write_bytes(raw)
        case = f"mutation {k} ({what})"
        try:
            code, out, err, first = _run(path, tmp_path / f"out{k:03d}")
        except BaseException as exc:  # noqa: BLE001 - the failure the test looks for
            raise AssertionError(f"{case} raised {type(exc).__name__}: {exc}") from exc
        assert "Traceback" not in err, f"{case}: {err}"
        assert first is not None and first < FIRST_OUTPUT, f"{case}: first output {first}"
        lines = [ln for ln in err.strip().splitlines()
                 if not ln.startswith("hysteresis-ftc sweep: note: ")]
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith("hysteresis-ftc sweep: error: "), \
                f"{case}: {err}"
        elif code == 1:
            assert len(lines) == 1 and "every one of the" in lines[0], f"{case}: {err}"
        else:
            assert code == 0, f"{case}: exit {code}: {err}"
            assert all(ln.startswith("hysteresis-ftc sweep: warning") for ln in lines), \
                f"{case}: {err}"
            assert " runs, " in out, f"{case}: {out}"
        outcomes[code] += 1
    took = time.monotonic() - started
    print(f"{N_MUTATIONS} mutations in {took:.1f} s: {outcomes[2]} refused, "
          f"{outcomes[0]} ran, {outcomes[1]} ran with every run failing")
    # the mutations are of every kind: some are refused, some still describe a study
    assert outcomes[2] >= N_MUTATIONS // 3 and outcomes[0] >= N_MUTATIONS // 10


#: ``simulate``'s keywords and the values the fuzz gives each (besides WEIRD).
_KEYWORDS = {"t_final": [0.01, 1e6], "n_points": [2, 3, 10**9], "initial": [[0.0] * 7],
             "method": ["LSODA", "RK45", "Euler"], "rtol": [1e-3], "atol": [1e-12],
             "max_step": [1e-3, 0.1], "state_bound": [1.0, 1e-3], "max_steps": [1, 3],
             "timeout": [None, 1e-9], "compiled": [], "backend": ["numba", "python", "c"],
             "jacobian": [], "driver": ["cvode", "input_output_response", "euler"]}


@pytest.mark.slow
def test_fuzzed_keywords_of_simulate_run_stop_or_name_the_keyword():
    system = H.tiny_loop().build({})
    rng = random.Random(2023)
    cases = [(kw, v) for kw, extra in _KEYWORDS.items() for v in WEIRD + extra]
    rng.shuffle(cases)
    assert len(cases) >= 300
    ran = refused = stopped = 0
    started = time.monotonic()
    for kw, value in cases:
        kwargs = {"n_points": 11, "timeout": 5.0, kw: value}
        t_final = kwargs.pop("t_final", 0.02)
        case = f"simulate(..., {kw}={value!r:.40})"
        start = time.monotonic()
        try:
            hf.simulate(system, t_final, **kwargs)
            ran += 1
        except hf.SimulationError:
            stopped += 1
        except (TypeError, ValueError) as exc:
            # the keyword, or the one it needs (method='RK4' needs max_step), by name
            named = re.match(r"The '(\w+)' parameter of simulate ", str(exc))
            assert named and (named.group(1) == kw or f"{kw}=" in str(exc)), \
                f"{case}: {exc}"
            refused += 1
        except BaseException as exc:  # noqa: BLE001 - the failure the test looks for
            raise AssertionError(f"{case} raised {type(exc).__name__}: {exc}") from exc
        assert time.monotonic() - start < FIRST_OUTPUT, case
    print(f"{len(cases)} calls in {time.monotonic() - started:.1f} s: {ran} ran, "
          f"{stopped} stopped, {refused} refused naming the keyword")
    assert ran and stopped and refused
