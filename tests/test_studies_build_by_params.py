"""A run's values set on the built loop are the loop built anew with them.

:meth:`Loop.build` sets the values that are python-control parameters of
one block on the loop it built first (the blocks concerned made again by
their factories) instead of building the loop anew. The reference here is
the other path, ``closed_loop`` with the values in its keywords, which
every study took before: the two loops must agree in every block's record
and parameters, the loop's own record, its initial state, and a trajectory.
"""

import numpy as np
import pytest

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.declare import block_info
from hysteresis_ftc.studies.sweep import Loop, ParameterError
from hysteresis_ftc.systems import closed_loop


def _anew(loop, values):
    """The loop built anew: closed_loop with the values in its keywords."""
    return closed_loop(loop.model, **loop.closed_loop_kwargs(values))


def _same_record(a, b, where):
    ra, rb = block_info(a), block_info(b)
    assert ra.factory == rb.factory, where
    assert ra.params.keys() == rb.params.keys(), where
    for key in ra.params:
        va, vb = ra.params[key], rb.params[key]
        if callable(va) and hasattr(va, "__qualname__"):  # a closure made per build
            assert (va.__module__, va.__qualname__) == (vb.__module__, vb.__qualname__)
            continue
        if isinstance(va, (int, float, np.ndarray, list, tuple)) and not isinstance(va, str):
            try:
                np.testing.assert_array_equal(np.asarray(va, dtype=float),
                                              np.asarray(vb, dtype=float), err_msg=where)
                continue
            except (TypeError, ValueError):
                pass
        assert repr(va) == repr(vb), f"{where}: {key}"
    np.testing.assert_array_equal(ra.x0, rb.x0, err_msg=where)


def _same_loop(fast, slow, where):
    assert fast is not slow
    assert [s.name for s in fast.syslist] == [s.name for s in slow.syslist], where
    for a, b in zip(fast.syslist, slow.syslist):
        _same_record(a, b, f"{where}, block {a.name}")
    _same_record(fast, slow, f"{where}, the loop")
    assert fast.params.keys() == slow.params.keys()
    for key in fast.params:
        np.testing.assert_array_equal(fast.params[key], slow.params[key],
                                      err_msg=f"{where}: params[{key!r}]")
    np.testing.assert_array_equal(hf.initial_state(fast), hf.initial_state(slow))


def _perturbed(loop, name):
    value = loop.nominal(name)
    return 1.25 * value if value else 0.5


LOOPS = {
    "paper case 3": lambda: Loop.paper(3),
    "backlash-like": lambda: Loop.paper(1, actuators=[
        blocks.backlash_like_actuator(name=f"actuator{j}", alpha=1.0, c=3.1635, B1=0.345)
        for j in (1, 2)]),
    "Prandtl-Ishlinskii": lambda: Loop.paper(2, actuators=[
        blocks.prandtl_ishlinskii_actuator(name=f"actuator{j}", p0=0.5,
                                           thresholds=[0.5, 1.5, 2.5, 3.5],
                                           weights=[0.125] * 4) for j in (1, 2)]),
}


@pytest.mark.parametrize("kind", sorted(LOOPS))
def test_every_name_set_on_the_built_loop_gives_the_loop_built_anew(kind):
    loop = LOOPS[kind]()
    names = sorted(loop._params_of())
    assert any(n.startswith("actuator1.") for n in names)
    assert not any(n.startswith(("plant.", "failure", "lag.", "actuators.")) for n in names)
    for name in names:
        values = {name: _perturbed(loop, name)}
        fast = loop._with_params(values)
        assert fast is not None, name
        _same_loop(fast, _anew(loop, values), f"{kind}, {name}")
    # several at once, an entry of a vector and a whole matrix among them
    values = {n: _perturbed(loop, n) for n in names[::3]}
    _same_loop(loop._with_params(values), _anew(loop, values), f"{kind}, {sorted(values)}")


def test_the_loop_set_by_params_simulates_as_the_loop_built_anew():
    loop = Loop.paper(3)
    values = {"actuator1.chi1": 0.7, "controller.c[1]": 40.0, "adaptation.Gamma": 2e-3}
    fast, slow = loop.build(values), _anew(loop, values)
    a = hf.simulate(fast, 4.0, n_points=401)  # across the stuck failure at 3 s
    b = hf.simulate(slow, 4.0, n_points=401)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=0)


@pytest.mark.parametrize("values", [
    {"plant.a[0]": 3.0}, {"failure2.at": 2.0}, {"lag.tau": 1e-3}, {"actuators.chi1": 0.8},
    {"actuator1.chi1": 0.7, "failure1.rho": 0.5}, {"case": 1}, {},
])
def test_what_the_loop_record_restates_builds_the_loop_anew(values):
    loop = Loop.paper(3)
    assert loop._with_params(values) is None
    _same_loop(loop.build(values), _anew(loop, values), repr(values))


def test_a_value_its_block_refuses_says_so_in_the_loop_words():
    with pytest.raises(ParameterError,
                       match=r"^Parameter 'actuator1\.chi1' = -1\.0 is out of its domain: The "
                             r"'chi1' parameter of bouc_wen_actuator must be"):
        Loop.paper(3).build({"actuator1.chi1": -1.0})
