"""The paper's Case 1 runs through the public API and tracks."""

import numpy as np

from hysteresis_ftc.studies.paper import run_case


def test_case1_tracks_with_the_error_floor_of_notes_item_4():
    response = run_case(1, t_final=2.0, n_points=401)
    e = np.asarray(response.outputs["e"])
    assert response.success
    # Theory, item 4: the first step leaves roughly (theta - a_hat) phi_1 / c_1
    # <= 0.5 * (1 + 1.3**2) / 60 ~ 2.2e-2 of error with the paper's gains.
    assert np.max(np.abs(e[response.time > 1.0])) < 3e-2
