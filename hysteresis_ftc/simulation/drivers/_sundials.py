"""CVODE stepped from compiled code: the fast mode with no call back into Python.

scikit-sundae calls the right-hand side and the Jacobian through Python:
every call builds two array views and enters a numba dispatcher, which costs
several times what the loop's compiled right-hand side itself does (a few
thousand calls a run). On this path the same SUNDIALS libraries, those
scikit-sundae ships and has loaded, are driven through :mod:`ctypes` for the
set-up and from a compiled loop for the steps: CVODE gets the loop's
``cvode_rhs_c`` and ``cvode_jac_c`` (``numba.cfunc`` versions of
``cvode_rhs`` and ``cvode_jac``, see :mod:`~hysteresis_ftc.codegen._python`)
as C functions, and :func:`_solve` calls ``CVode`` for every output time
as scikit-sundae's ``solve`` does. The solver is created with scikit-sundae's
options and defaults and called in its order, so that both make the same
steps to the last bit; the driver's stepwise mode, which judges a segment
that fails, still runs on scikit-sundae and retraces them.

:func:`library` is ``None`` where the libraries cannot be found (a
scikit-sundae built against a system SUNDIALS, a platform whose wheels lay
them out otherwise): the driver then uses scikit-sundae's own ``solve``.
"""

from __future__ import annotations

import ctypes
import functools
import weakref
from pathlib import Path
from typing import Any, NamedTuple

import numba
import numpy as np

from ...codegen import ffi_intrinsics

__all__ = ["library", "DirectCvode"]

# from cvode.h and sundials_types.h (SUNDIALS 7)
_CV_BDF = 2
_CV_NORMAL = 1
_CV_TSTOP_RETURN = 1
_CV_ROOT_RETURN = 2
#: scikit-sundae's defaults of the options the driver does not set.
_FIRST_STEP, _MIN_STEP, _MAX_ORDER = 0.0, 0.0, 5
_MAX_NONLIN_ITERS, _MAX_CONV_FAILS = 3, 10

#: The libraries, by the name their file begins with.
_LIBRARIES = ("libsundials_core", "libsundials_nvecserial", "libsundials_sunmatrixdense",
              "libsundials_sunlinsoldense", "libsundials_cvode")

_p, _i, _l, _d = ctypes.c_void_p, ctypes.c_int, ctypes.c_long, ctypes.c_double
_idx = ctypes.c_int64  # sunindextype (64-bit in scikit-sundae's builds)
#: The SUNDIALS whose interface the signatures below are (scikit-sundae 1.x).
_MAJOR = 7
_SIGNATURES = {
    "SUNDIALSGetVersionNumber": (_i, [ctypes.POINTER(_i)] * 3 + [ctypes.c_char_p, _i]),
    "SUNContext_Create": (_i, [_i, ctypes.POINTER(_p)]),
    "SUNContext_Free": (_i, [ctypes.POINTER(_p)]),
    "SUNContext_ClearErrHandlers": (_i, [_p]),
    "N_VNew_Serial": (_p, [_idx, _p]),
    "N_VDestroy": (None, [_p]),
    "N_VGetArrayPointer": (_p, [_p]),
    "SUNDenseMatrix": (_p, [_idx, _idx, _p]),
    "SUNDenseMatrix_Data": (_p, [_p]),
    "SUNMatDestroy": (None, [_p]),
    "SUNLinSol_Dense": (_p, [_p, _p, _p]),
    "SUNLinSolFree": (_i, [_p]),
    "CVodeCreate": (_p, [_i, _p]),
    "CVodeFree": (None, [ctypes.POINTER(_p)]),
    "CVodeInit": (_i, [_p, _p, _d, _p]),
    "CVodeReInit": (_i, [_p, _d, _p]),
    "CVodeSStolerances": (_i, [_p, _d, _d]),
    "CVodeSetUserData": (_i, [_p, _p]),
    "CVodeSetLinearSolver": (_i, [_p, _p, _p]),
    "CVodeSetJacFn": (_i, [_p, _p]),
    "CVodeSetMaxNonlinIters": (_i, [_p, _i]),
    "CVodeSetMaxConvFails": (_i, [_p, _i]),
    "CVodeSetInitStep": (_i, [_p, _d]),
    "CVodeSetMinStep": (_i, [_p, _d]),
    "CVodeSetMaxStep": (_i, [_p, _d]),
    "CVodeSetMaxOrd": (_i, [_p, _i]),
    "CVodeSetMaxNumSteps": (_i, [_p, _l]),
    "CVodeSetStopTime": (_i, [_p, _d]),
    "CVodeClearStopTime": (_i, [_p]),
    "CVodeGetNumRhsEvals": (_i, [_p, ctypes.POINTER(_l)]),
    "CVodeGetNumJacEvals": (_i, [_p, ctypes.POINTER(_l)]),
    "CVode": (_i, [_p, _d, _p, ctypes.POINTER(_d), _i]),
}


def _library_files():
    """The files of :data:`_LIBRARIES` in scikit-sundae's wheel, or None."""
    import sksundae
    import sksundae._cy_cvode  # noqa: F401 - loads the libraries into the process

    root = Path(sksundae.__file__).resolve().parent
    for folder in (root.parent / "scikit_sundae.libs", root / ".dylibs", root):
        found = []
        for stem in _LIBRARIES:
            hits = sorted(folder.glob(f"{stem}-*.so*")) + sorted(folder.glob(f"{stem}*.dylib")) \
                + sorted(folder.glob(f"{stem}*.dll"))
            if not hits:
                break
            found.append(hits[0])
        else:
            return found
    return None


@functools.lru_cache(maxsize=1)
def library() -> Any:
    """The SUNDIALS functions of scikit-sundae's libraries (a namespace), or ``None``.

    Examples
    --------
    >>> from hysteresis_ftc.simulation.drivers._sundials import library
    >>> library() is None or callable(library().CVode)
    True
    """
    try:
        files = _library_files()
        if files is None:
            return None
        libs = [ctypes.CDLL(str(path)) for path in files]
        funcs = {}
        for name, (restype, argtypes) in _SIGNATURES.items():
            fn = next((getattr(lib, name) for lib in libs if hasattr(lib, name)), None)
            if fn is None:
                return None
            fn.restype, fn.argtypes = restype, argtypes
            funcs[name] = fn
    except (ImportError, OSError):
        return None
    major, minor, patch = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
    label = ctypes.create_string_buffer(32)
    if (funcs["SUNDIALSGetVersionNumber"](ctypes.byref(major), ctypes.byref(minor),
                                          ctypes.byref(patch), label, 32) != 0
            or major.value != _MAJOR):
        return None  # another interface than these signatures: scikit-sundae's solve
    address = {name: ctypes.cast(fn, ctypes.c_void_p).value for name, fn in funcs.items()}
    return type("Sundials", (), {**funcs, "address": address})


_ffi = ffi_intrinsics()
_pointer, _call_pointer, _call_cvode = (_ffi["pointer"], _ffi["call_pointer"],
                                        _ffi["call_cvode"])


@numba.njit(cache=True)
def _solve(cvode, get_data, mem, yvec, times, T, Y, tret):  # pragma: no cover - compiled
    """``CVode`` to every time of ``times`` after the first, as scikit-sundae's
    ``solve`` calls it (the stop time at the last one set by the caller):
    ``(rows filled, last flag)``, the row of a failure where it stopped."""
    n = Y.shape[1]
    y = numba.carray(_call_pointer(get_data, _pointer(yvec)), n, np.float64)
    tret_p = _pointer(tret.ctypes.data)
    for i in range(n):
        Y[0, i] = y[i]
    T[0] = times[0]
    ind = 1
    flag = 0
    while True:
        flag = _call_cvode(cvode, _pointer(mem), times[ind], _pointer(yvec), tret_p,
                           np.int32(_CV_NORMAL))
        stop = flag == _CV_TSTOP_RETURN or ind == times.size - 1 or flag < 0
        if flag != _CV_ROOT_RETURN or stop:
            T[ind] = tret[0]
            for i in range(n):
                Y[ind, i] = y[i]
            ind += 1
        if stop:
            break
    return ind, flag


class Solution(NamedTuple):
    """What one :meth:`DirectCvode.solve` returns, named as scikit-sundae's result."""

    t: np.ndarray
    y: np.ndarray
    success: bool
    status: int
    nfev: int
    njev: int


class DirectCvode:
    """One CVODE solver (BDF, dense Newton) over a loop's C right-hand side.

    Parameters
    ----------
    n : int
        Number of states.
    rhs, jac : numba cfunc, jac may be None
        The loop's ``cvode_rhs_c`` and ``cvode_jac_c`` (without ``jac``
        CVODE forms the Jacobian by differences).
    params, work : 1-D float arrays
        The loop's parameters and the run's work array, as the loop's
        ``cvode_rhs`` takes them (held here: the compiled functions read them
        by address).
    rtol, atol, max_num_steps, max_step
        As scikit-sundae's options of the same names.
    """

    def __init__(self, n: int, rhs: Any, jac: Any, params: np.ndarray, work: np.ndarray,
                 *, rtol: float, atol: float, max_num_steps: int, max_step: float) -> None:
        lib = library()
        if lib is None:  # pragma: no cover - the caller checks
            raise RuntimeError("the SUNDIALS libraries of scikit-sundae were not found")
        self.lib, self.n = lib, int(n)
        self.params, self.work = params, work
        self.header = np.array([lib.address["N_VGetArrayPointer"],
                                lib.address["SUNDenseMatrix_Data"],
                                params.ctypes.data, params.size, work.ctypes.data, work.size,
                                self.n, 0], dtype=np.int64)
        self.rhs, self.jac = rhs, jac
        self.options = (float(rtol), float(atol), int(max_num_steps), float(max_step))
        ctx, mem = ctypes.c_void_p(), ctypes.c_void_p()
        self._check(lib.SUNContext_Create(0, ctypes.byref(ctx)), "SUNContext_Create")
        self.ctx, self.mem = ctx, mem
        #: what the finalizer frees (filled as it is made)
        self._owned: dict[str, Any] = {"ctx": ctx, "mem": mem}
        weakref.finalize(self, _free, lib, self._owned)
        lib.SUNContext_ClearErrHandlers(ctx)  # silent: the driver reports failures itself
        self.y = self._owned["y"] = lib.N_VNew_Serial(self.n, ctx)
        mem.value = lib.CVodeCreate(_CV_BDF, ctx)
        if not self.y or not mem.value:
            raise MemoryError("SUNDIALS could not allocate the solver")
        self._check(lib.CVodeSetUserData(mem, self.header.ctypes.data), "CVodeSetUserData")
        self.initialised = False
        self.tret = np.zeros(1)

    @staticmethod
    def _check(flag, what):
        if flag < 0:
            raise RuntimeError(f"{what} failed with flag {flag}")

    def _set_y(self, y0):
        data = self.lib.N_VGetArrayPointer(self.y)
        np.ctypeslib.as_array(ctypes.cast(data, ctypes.POINTER(ctypes.c_double)),
                              (self.n,))[:] = y0

    def _setup(self, t0):
        lib, mem = self.lib, self.mem
        rtol, atol, max_num_steps, max_step = self.options
        self._check(lib.CVodeInit(mem, self.rhs.address, t0, self.y), "CVodeInit")
        self._check(lib.CVodeSStolerances(mem, rtol, atol), "CVodeSStolerances")
        self.A = self._owned["A"] = lib.SUNDenseMatrix(self.n, self.n, self.ctx)
        self.LS = self._owned["LS"] = lib.SUNLinSol_Dense(self.y, self.A, self.ctx)
        if not self.A or not self.LS:
            raise MemoryError("SUNDIALS could not allocate the linear solver")
        self._check(lib.CVodeSetLinearSolver(mem, self.LS, self.A), "CVodeSetLinearSolver")
        if self.jac is not None:
            self._check(lib.CVodeSetJacFn(mem, self.jac.address), "CVodeSetJacFn")
        self._check(lib.CVodeSetMaxNonlinIters(mem, _MAX_NONLIN_ITERS), "CVodeSetMaxNonlinIters")
        self._check(lib.CVodeSetMaxConvFails(mem, _MAX_CONV_FAILS), "CVodeSetMaxConvFails")
        self._check(lib.CVodeSetInitStep(mem, _FIRST_STEP), "CVodeSetInitStep")
        self._check(lib.CVodeSetMinStep(mem, _MIN_STEP), "CVodeSetMinStep")
        self._check(lib.CVodeSetMaxStep(mem, max_step), "CVodeSetMaxStep")
        self._check(lib.CVodeSetMaxOrd(mem, _MAX_ORDER), "CVodeSetMaxOrd")
        self._check(lib.CVodeSetMaxNumSteps(mem, max_num_steps), "CVodeSetMaxNumSteps")
        self.initialised = True

    def solve(self, times: np.ndarray, y0: np.ndarray) -> Solution:
        """The states at ``times`` from ``y0`` at ``times[0]`` (scikit-sundae's
        ``solve``): on a failure, the rows up to the last time reached and the
        point where CVODE stopped."""
        lib, mem = self.lib, self.mem
        times = np.ascontiguousarray(times, dtype=float)
        self._set_y(np.asarray(y0, dtype=float))
        if self.initialised:
            self._check(lib.CVodeReInit(mem, times[0], self.y), "CVodeReInit")
        else:
            self._setup(float(times[0]))
        self._check(lib.CVodeSetStopTime(mem, times[-1]), "CVodeSetStopTime")
        T = np.empty(times.size)
        Y = np.empty((times.size, self.n))
        rows, flag = _solve(lib.address["CVode"], lib.address["N_VGetArrayPointer"],
                            mem.value, self.y, times, T, Y, self.tret)
        lib.CVodeClearStopTime(mem)
        nfev, njev = ctypes.c_long(0), ctypes.c_long(0)
        lib.CVodeGetNumRhsEvals(mem, ctypes.byref(nfev))
        lib.CVodeGetNumJacEvals(mem, ctypes.byref(njev))
        return Solution(T[:rows], Y[:rows], flag >= 0, int(flag), nfev.value, njev.value)


def _free(lib, owned):
    """Release a solver's SUNDIALS objects (when its owner is collected)."""
    if owned["mem"].value:
        lib.CVodeFree(ctypes.byref(owned["mem"]))
    if owned.get("LS"):
        lib.SUNLinSolFree(owned["LS"])
    if owned.get("A"):
        lib.SUNMatDestroy(owned["A"])
    if owned.get("y"):
        lib.N_VDestroy(owned["y"])
    if owned["ctx"].value:
        lib.SUNContext_Free(ctypes.byref(owned["ctx"]))
