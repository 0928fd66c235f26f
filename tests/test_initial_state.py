"""initial_state: initial values by name, with defaults taken from the blocks."""

import math
import re

import control as ct
import numpy as np
import pytest

from hysteresis_ftc import initial_state, simulate
from hysteresis_ftc.blocks import actuator_lag, bouc_wen_actuator
from hysteresis_ftc.systems import paper


@pytest.fixture(scope="module")
def loop():
    return paper.closed_loop_case(1)


def by_label(system, x0):
    assert x0.shape == (system.nstates,)
    return dict(zip(system.state_labels, x0.tolist()))


def test_paper_defaults_come_from_the_blocks(loop):
    x = by_label(loop, initial_state(loop))
    # (26): x0 = [0.3, 0], a_hat = 1.5, k_hat = [0.4, 0, 0]; zeta0 = 0
    assert x == {
        "plant_x[0]": 0.3, "plant_x[1]": 0.0,
        "adaptation_a_hat[0]": 1.5,
        "adaptation_k_hat[0]": 0.4, "adaptation_k_hat[1]": 0.0,
        "adaptation_k_hat[2]": 0.0,
        "actuator1_zeta": 0.0, "actuator2_zeta": 0.0,
    }
    assert initial_state(loop, {}).tolist() == initial_state(loop).tolist()
    assert initial_state(loop, None).tolist() == initial_state(loop).tolist()


@pytest.mark.parametrize("values, expected", [
    ({"plant.x": [1.0, -2.0]}, {"plant_x[0]": 1.0, "plant_x[1]": -2.0}),
    ({"plant.x[1]": 5.0}, {"plant_x[1]": 5.0}),
    ({"plant.x[0]": 0.1, "plant.x[1]": 0.2}, {"plant_x[0]": 0.1, "plant_x[1]": 0.2}),
    ({"adaptation.k_hat": [1.0, 2.0, 3.0]},
     {"adaptation_k_hat[0]": 1.0, "adaptation_k_hat[1]": 2.0,
      "adaptation_k_hat[2]": 3.0}),
    ({"adaptation.a_hat[0]": 2.0}, {"adaptation_a_hat[0]": 2.0}),
    ({"adaptation.a_hat": [2.0]}, {"adaptation_a_hat[0]": 2.0}),
    ({"actuator1.zeta": 0.5}, {"actuator1_zeta": 0.5}),
    ({"actuator2.zeta": -0.25, "actuator1.zeta": 0.75},
     {"actuator1_zeta": 0.75, "actuator2_zeta": -0.25}),
    ({"plant_x[0]": 7.0}, {"plant_x[0]": 7.0}),                  # the raw label
    ({"adaptation_k_hat[2]": -1.0}, {"adaptation_k_hat[2]": -1.0}),
    ({"plant.x": np.array([0.5, 0.6])}, {"plant_x[0]": 0.5, "plant_x[1]": 0.6}),
])
def test_values_by_name(loop, values, expected):
    defaults = by_label(loop, initial_state(loop))
    x = by_label(loop, initial_state(loop, values))
    assert x == {**defaults, **expected}


def test_overrides_do_not_change_the_defaults(loop):
    before = initial_state(loop).copy()
    x = initial_state(loop, {"plant.x": [9.0, 9.0]})
    x[:] = -1.0
    assert initial_state(loop).tolist() == before.tolist()


def test_defaults_follow_the_case_overrides():
    loop = paper.closed_loop_case(2, x0=[0.1, -0.2], a_hat0=[2.0],
                                  k_hat0=[1.0, 0.5, 0.25],
                                  actuators=dict(zeta0=0.3))
    x = by_label(loop, initial_state(loop))
    assert x["plant_x[0]"] == 0.1 and x["plant_x[1]"] == -0.2
    assert x["adaptation_a_hat[0]"] == 2.0
    assert [x[f"adaptation_k_hat[{i}]"] for i in range(3)] == [1.0, 0.5, 0.25]
    assert x["actuator1_zeta"] == 0.3 and x["actuator2_zeta"] == 0.3


def test_loop_with_lag_has_lag_states():
    loop = paper.closed_loop_case(1, lag=1e-3)
    x = by_label(loop, initial_state(loop, {"lag2.w": 4.0}))
    assert x["lag1_w"] == 0.0 and x["lag2_w"] == 4.0
    assert x["plant_x[0]"] == 0.3


def test_hand_built_diagram_takes_defaults_from_its_blocks():
    # not a closed_loop: two blocks wired by hand
    lag = actuator_lag(name="lag", tau=0.1, w0=2.0)
    act = bouc_wen_actuator(name="act", zeta0=0.5)
    sys = ct.interconnect([lag, act], connections=[["act.uc", "lag.w"],
                                                    ["act.uc_dot", "lag.w_dot"]],
                          inplist=["lag.uc"], outlist=["act.v"], inputs=["uc"],
                          outputs=["v"])
    assert by_label(sys, initial_state(sys)) == {"lag_w": 2.0, "act_zeta": 0.5}
    assert by_label(sys, initial_state(sys, {"act.zeta": -0.1})) == {
        "lag_w": 2.0, "act_zeta": -0.1}


@pytest.mark.parametrize("key", ["zeta", "actuator.zeta"])
def test_single_block(key):
    act = bouc_wen_actuator(zeta0=0.3)
    assert initial_state(act).tolist() == [0.3]
    assert initial_state(act, {key: -0.2}).tolist() == [-0.2]


def test_simulation_starts_where_asked(loop):
    resp = simulate(loop, 0.01, n_points=3,
                    initial={"plant.x": [0.2, 0.1], "adaptation.k_hat": [0.5, 0.1, 0.2],
                             "actuator2.zeta": 0.4})
    x0 = by_label(loop, np.asarray(resp.states)[:, 0])
    expected = {"plant_x[0]": 0.2, "plant_x[1]": 0.1, "adaptation_a_hat[0]": 1.5,
                "adaptation_k_hat[0]": 0.5, "adaptation_k_hat[1]": 0.1,
                "adaptation_k_hat[2]": 0.2, "actuator1_zeta": 0.0,
                "actuator2_zeta": 0.4}
    assert x0 == pytest.approx(expected, rel=1e-12, abs=1e-12)


# --------------------------------------------------------------------------
# Rejected values.
# --------------------------------------------------------------------------

STATES_LISTED = re.escape("Its states are ['plant_x[0]', 'plant_x[1]', "
                          "'adaptation_a_hat[0]'")


@pytest.mark.parametrize("key", ["plant.z", "plant.x[2]", "actuator3.zeta",
                                 "controller.uc", "x", "plant_xi", "adaptation.k"])
def test_unknown_name_lists_the_states(loop, key):
    with pytest.raises(ValueError, match=re.escape(f"names the state {key!r}")
                       + ".*" + STATES_LISTED):
        initial_state(loop, {key: 0.0})


@pytest.mark.parametrize("key, value, n", [
    ("plant.x", [1.0, 2.0, 3.0], 2),
    ("plant.x", [[1.0, 2.0]], 2),
    ("adaptation.k_hat", [1.0, 2.0], 3),
    ("plant.x[0]", [1.0, 2.0], 1),
    ("actuator1.zeta", [], 1),
])
def test_wrong_length(loop, key, value, n):
    with pytest.raises(ValueError, match=re.escape(
            f"The 'values' parameter of initial_state must be a dict whose value of "
            f"{key!r} is {n} float(s)")):
        initial_state(loop, {key: value})


@pytest.mark.parametrize("value", [math.nan, math.inf, [0.3, math.nan]])
def test_non_finite_value(loop, value):
    key = "plant.x" if isinstance(value, list) else "plant.x[0]"
    with pytest.raises(ValueError, match=re.escape(f"whose value of {key!r} is finite")):
        initial_state(loop, {key: value})


def test_values_must_be_a_dict(loop):
    with pytest.raises(TypeError, match="The 'values' parameter of initial_state "
                       "must be a dict"):
        initial_state(loop, [0.3, 0.0])


def test_keys_must_be_names(loop):
    with pytest.raises(TypeError, match="The 'values' parameter of initial_state must "
                       "be a dict whose keys are state names"):
        initial_state(loop, {0: 0.3})
