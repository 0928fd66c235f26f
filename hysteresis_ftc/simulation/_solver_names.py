"""The names of the drivers and methods :func:`~hysteresis_ftc.simulate` integrates with.

Kept apart from the solvers so that a study file's parser checks a method's
name without importing scipy.
"""

#: :func:`scipy.integrate.solve_ivp` methods, by their scipy names.
SCIPY_METHODS = ("LSODA", "Radau", "BDF", "RK45", "RK23", "DOP853")

#: The package's fixed-step methods (:mod:`hysteresis_ftc.simulation._rk4`).
FIXED_STEP_METHODS = ("RK4",)

METHODS = SCIPY_METHODS + FIXED_STEP_METHODS

#: What integrates a loop's segments: SUNDIALS CVODE, or python-control's
#: ``input_output_response`` over ``solve_ivp`` (``"auto"`` chooses).
DRIVERS = ("auto", "cvode", "input_output_response")


def method_conflict(driver, method):
    """Why ``method`` cannot go with ``driver``, or ``None`` if it can.

    CVODE is one method, its own BDF: a ``solve_ivp`` method (``None`` for
    none) needs the other driver. :func:`~hysteresis_ftc.simulate`, a
    study's solver options and a study file all refuse with this reason.
    """
    if driver == "cvode" and method is not None:
        return ("CVODE integrates with its own BDF; a solve_ivp method needs "
                "driver='input_output_response' or 'auto'")
    return None
