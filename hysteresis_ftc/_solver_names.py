"""The names of the drivers and methods :func:`~hysteresis_ftc.simulate` integrates with.

Kept apart from the solvers so that a study file's parser checks a method's
name without importing scipy.
"""

#: ``scipy.integrate.solve_ivp`` methods, by their scipy names.
SCIPY_METHODS = ("LSODA", "Radau", "BDF", "RK45", "RK23", "DOP853")

#: The package's fixed-step methods (:mod:`hysteresis_ftc._fixed_step`).
FIXED_STEP_METHODS = ("RK4",)

METHODS = SCIPY_METHODS + FIXED_STEP_METHODS

#: What integrates a loop's segments: SUNDIALS CVODE, or python-control's
#: ``input_output_response`` over ``solve_ivp`` (``"auto"`` chooses).
DRIVERS = ("auto", "cvode", "input_output_response")
