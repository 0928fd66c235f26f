"""Sensing and diagnosis: sampled-data loops, state estimation, failure detection.

The paper's controller sees the exact state in continuous time. This
subpackage puts it on a computer: :func:`simulate_sampled` runs the
continuous plant, actuators and failures between sampling instants and the
controller at a sample period with a zero-order hold, noisy quantised
sensors and an optional computation delay; :func:`ukf_estimator` estimates
the unmeasured states with filterpy's unscented Kalman filter on the
declared model; :func:`failure_detector` is an interacting-multiple-model
bank (filterpy's ``IMMEstimator``) with one hypothesis per failure mode;
:func:`identify_bouc_wen` fits the hysteresis parameters to recorded
actuator data.
"""

from ._detector import detection_report as detection_report, failure_detector as failure_detector
from ._estimator import ukf_estimator as ukf_estimator
from ._identify import (
    BoucWenFit as BoucWenFit,
    bouc_wen_response as bouc_wen_response,
    identify_bouc_wen as identify_bouc_wen,
)
from ._process import (
    actuated_plant as actuated_plant,
    flat_process as flat_process,
    memory_projection as memory_projection,
)
from ._sampled import simulate_sampled as simulate_sampled

__all__ = [
    "BoucWenFit",
    "actuated_plant",
    "bouc_wen_response",
    "detection_report",
    "failure_detector",
    "flat_process",
    "identify_bouc_wen",
    "memory_projection",
    "simulate_sampled",
    "ukf_estimator",
]
