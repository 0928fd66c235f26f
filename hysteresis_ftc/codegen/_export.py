"""The designed controller as portable C: :func:`export_c`, and its compiled step.

:func:`export_c` prints a loop's digital controller
(:class:`~hysteresis_ftc.codegen.DigitalStep`) as C99 for a real-time
target and writes it, with a CMake file and a README, into a directory.
:meth:`CExport.load` builds the same files with the system's C compiler
into the cache directory and loads them through ``ctypes``
(:class:`CompiledStep`), which is how
:func:`~hysteresis_ftc.sensing.simulate_sampled` runs the exported code in
the loop (``computer=``).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..cache import cache_dir
from ..declare import fail
from ..errors import ParameterError
from ._c import PRECISIONS, state_fields, step_sources
from ._step import REFERENCES, RESERVED, DigitalStep, digital_step

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

    import control as ct

__all__ = ["export_c", "CExport", "CompiledStep", "CompilerError", "c_compiler",
           "COMPILE_FLAGS", "shared_library"]

_CALLER = "export_c"
_NAME = re.compile(r"^[a-z][a-z0-9_]{0,19}$")

#: The flags :meth:`CExport.load` builds with: C99, every warning an error,
#: and in single precision ``-Wdouble-promotion`` (a stray double is an error).
COMPILE_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2")


class CompilerError(RuntimeError):
    """The system's C compiler is missing, or refused the exported code."""


def _package_version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hysteresis-ftc")
    except PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True, eq=False)
class CExport:
    """What :func:`export_c` wrote, and how to run it.

    Attributes
    ----------
    directory : pathlib.Path
    header, source, cmake, readme : pathlib.Path
        ``<name>.h``, ``<name>.c``, ``CMakeLists.txt``, ``README.md``.
    name : str
        The prefix of the C names.
    precision : {"double", "float"}
    Ts : float
        The sample period in seconds.
    inputs : tuple of str
        The measured signals in the order the step reads them from ``x[]``
        (``("x[0]", "x[1]")``).
    references : tuple of str
        With ``reference="input"``, what ``yr[]`` holds (``("yr[0]", "yr[1]",
        "yr[2]")``: ``y_r`` and its derivatives); empty otherwise.
    outputs : tuple of str
        The commands in ``u[]`` (``("uc[0]", "uc[1]")``).
    estimates : dict
        ``{"a_hat": q, "k_hat": m + 1}``, the sizes of the estimates (0 for a
        controller that does not adapt).
    errors : tuple of str
        The error coordinates in ``z[]`` (``("z[0]", "z[1]")``).
    compensated : bool
        Whether the estimates' sums are compensated (single precision).
    step : DigitalStep
        What the code computes, as data.

    Examples
    --------
    >>> import tempfile
    >>> from hysteresis_ftc.codegen import export_c
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     export = export_c(paper.closed_loop_case(1), folder, Ts=1e-3)
    ...     names = sorted(path.name for path in export.directory.iterdir())
    >>> names
    ['CMakeLists.txt', 'README.md', 'controller.c', 'controller.h']
    >>> export.estimates, export.errors, export.precision
    ({'a_hat': 1, 'k_hat': 3}, ('z[0]', 'z[1]'), 'double')
    """

    directory: Path
    header: Path
    source: Path
    cmake: Path
    readme: Path
    name: str
    precision: str
    Ts: float
    inputs: tuple
    references: tuple
    outputs: tuple
    estimates: dict
    errors: tuple
    compensated: bool
    step: DigitalStep = field(repr=False)
    texts: dict = field(repr=False, default_factory=dict)

    def load(self, *, compiler: str | None = None) -> CompiledStep:
        """The step, built with the system's C compiler and loaded through ctypes.

        Built once per source (a shared library in the cache directory,
        :func:`hysteresis_ftc.cache.cache_dir`) with :data:`COMPILE_FLAGS`,
        from the header and source as :func:`export_c` wrote them (a later
        edit of the files on disk is not what runs: export again).

        Parameters
        ----------
        compiler : str, optional
            The compiler's command; by default ``$CC``, else the first of
            ``cc``, ``gcc``, ``clang`` found.

        Raises
        ------
        CompilerError
            When no compiler is found or it refuses the code.
        """
        return CompiledStep(self, compiler=compiler)


def export_c(loop: ct.InterconnectedSystem, directory: str | os.PathLike[str], *, Ts: float,
             precision: str = "double",
             name: str = "controller", reference: str = "expression",
             compensated: bool | None = None) -> CExport:
    """Write the designed controller of ``loop`` as C99 for a real-time target.

    The step of the digital controller, what
    :func:`~hysteresis_ftc.sensing.simulate_sampled`'s computer does at each
    sampling instant, is printed from the blocks' equations: the command
    (5)-(11) at ``t`` from the measured signals and the current estimates,
    then the estimates one period later by forward Euler of the update
    laws (12)-(13). The code is C99 with ``<math.h>`` only, no allocation,
    no recursion, no loop, no mutable global (any number of controllers in
    one program), every name prefixed by ``<name>_``, one assignment a line
    with the design's names and the paper's equation numbers; it builds
    without a warning under gcc and clang with ``-std=c99 -Wall -Wextra
    -Wpedantic -Werror`` (and ``-Wdouble-promotion`` in single precision).

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`hysteresis_ftc.systems.closed_loop`, with any relative
        degree, actuators, unknown parameters, zero dynamics and gain
        reading, and the paper's controller, a baseline
        (:mod:`hysteresis_ftc.blocks.controllers`) or a controller block of
        one's own declared by equations
        (:func:`~hysteresis_ftc.blocks.equations_block`).
    directory : str or os.PathLike
        Where to write ``<name>.h``, ``<name>.c``, ``CMakeLists.txt`` (a
        static library target ``<name>``) and ``README.md``; made if it does
        not exist. Files of these names are replaced, atomically.
    Ts : float, > 0
        The sample period in seconds.
    precision : {"double", "float"}, default="double"
        The arithmetic of the step (the type ``<name>_real``). Time is
        ``double`` in both, and so are the functions of time alone (the
        reference and the high gain), rounded once; in single precision the
        estimates' sums are compensated (Kahan), without which adaptation
        stalls (see the Deployment page).
    name : str, default="controller"
        The prefix of every C name: 1 to 20 lower-case letters, digits or
        ``_``, starting with a letter.
    reference : {"expression", "input"}, default="expression"
        ``"expression"`` prints the loop's reference ``y_r(t)`` and its
        derivatives into the step; ``"input"`` makes ``y_r, y_r', ...,
        y_r^(rho)`` an input of the step (``yr[]``).
    compensated : bool or None, default=None
        Sum the estimates' increments with Kahan's compensated summation
        (three more operations and one more number of state per estimate).
        ``None`` does so in single precision only, where a plain sum loses
        the increments below half a unit in the last place (the Deployment
        page measures it); ``False`` there gives the plain sum of a
        hand-written single-precision controller, for comparisons.

    Returns
    -------
    CExport
        The paths, the signals of each array, and :meth:`CExport.load`.

    Raises
    ------
    ValueError or TypeError
        One clear error for a bad argument (naming it): an unknown
        ``precision``, a ``Ts`` that is not a finite float > 0, a ``name``
        that is no identifier, a loop whose controller cannot be printed
        (naming the block and why), a ``directory`` that cannot be
        written. Nothing is written then.

    Examples
    --------
    >>> import tempfile
    >>> from hysteresis_ftc.codegen import export_c
    >>> from hysteresis_ftc.systems import paper
    >>> out = export_c(paper.closed_loop_case(1), tempfile.mkdtemp(), Ts=1e-3)
    >>> out.inputs, out.outputs, out.estimates
    (('x[0]', 'x[1]'), ('uc[0]', 'uc[1]'), {'a_hat': 1, 'k_hat': 3})
    >>> out.header.name, out.source.name
    ('controller.h', 'controller.c')
    """
    if not isinstance(precision, str) or precision not in PRECISIONS:
        fail(_CALLER, "precision", f"one of {list(PRECISIONS)}", precision)
    if not isinstance(name, str) or not _NAME.match(name) or name in RESERVED:
        fail(_CALLER, "name", "1 to 20 lower-case letters, digits or '_', starting with "
             "a letter, and not a C keyword", name,
             TypeError if not isinstance(name, str) else ValueError)
    if not isinstance(reference, str) or reference not in REFERENCES:
        fail(_CALLER, "reference", f"one of {list(REFERENCES)}", reference)
    if not isinstance(directory, (str, os.PathLike)):
        fail(_CALLER, "directory", "a path (str or os.PathLike)", directory, TypeError)
    if compensated is not None and not isinstance(compensated, bool):
        fail(_CALLER, "compensated", "None, True or False", compensated, TypeError)
    step = digital_step(loop, Ts=Ts, reference=reference)
    if compensated is None:
        compensated = precision == "float"
    header, source = step_sources(step, name, precision, version=_package_version(),
                                  compensated=compensated)
    texts = {f"{name}.h": header, f"{name}.c": source, "CMakeLists.txt": _cmake(name),
             "README.md": _readme(step, name, precision)}
    directory = Path(directory)
    _write_all(directory, texts)
    sizes = step.sizes
    return CExport(
        directory=directory, header=directory / f"{name}.h",
        source=directory / f"{name}.c", cmake=directory / "CMakeLists.txt",
        readme=directory / "README.md", name=name, precision=precision, Ts=step.Ts,
        inputs=tuple(q.name for q in step.inputs),
        references=tuple(q.name for q in step.references),
        outputs=tuple(q.name for q in step.commands),
        estimates={"a_hat": sizes["a_hat"], "k_hat": sizes["k_hat"]},
        errors=tuple(q.name for q in step.errors), compensated=compensated, step=step,
        texts=texts)


def _write_all(directory, texts):
    """Write every file or none: temporary files first, then renamed in place;
    a directory made here is removed again on failure."""
    made, temps = [], []
    try:
        missing = []
        probe = directory
        while not probe.exists():
            missing.append(probe)
            probe = probe.parent
        for d in reversed(missing):
            d.mkdir()
            made.append(d)
        if not directory.is_dir():
            raise NotADirectoryError(f"{directory} is not a directory")
        umask = os.umask(0)
        os.umask(umask)
        for filename, text in texts.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{filename}.", suffix=".tmp", dir=directory)
            temps.append(Path(tmp))
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.chmod(tmp, 0o666 & ~umask)  # as a file made by open(), not mkstemp's 0600
        for (filename, _), tmp in zip(texts.items(), temps):
            os.replace(tmp, directory / filename)
        temps = []
    except OSError as exc:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()
        for d in reversed(made):
            with contextlib.suppress(OSError):
                d.rmdir()
        raise ParameterError(_CALLER, "directory", "a directory that can be written "
                             f"({exc.strerror or exc})", str(directory)) from exc


def _cmake(name):
    return f"""\
# The exported controller {name} as a static library (hysteresis_ftc.codegen.export_c).
cmake_minimum_required(VERSION 3.10)
project({name} C)

add_library({name} STATIC {name}.c)
target_include_directories({name} PUBLIC ${{CMAKE_CURRENT_SOURCE_DIR}})
set_target_properties({name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                      C_EXTENSIONS OFF)
# <math.h> lives in libm on most hosted targets
find_library({name.upper()}_LIBM m)
if({name.upper()}_LIBM)
  target_link_libraries({name} PUBLIC ${{{name.upper()}_LIBM}})
endif()
"""


def _readme(step, name, precision):
    N = name.upper()
    yr = ", yr" if step.references else ""
    kahan = (", and so does the compensated summation of the estimates"
             if precision == "float" else "")
    return f"""\
# {name}: the digital controller of `{step.loop}`

Exported by hysteresis_ftc (`hysteresis_ftc.codegen.export_c`): the
adaptive backstepping controller (5)-(11) with its update laws (12)-(13),
run at the period Ts = {step.Ts!r} s, in {precision} precision. The
equation numbers in the code are the paper's (the documentation's Theory
page).

* `{name}.h`: the interface, with the signal of every array index;
* `{name}.c`: the step, C99 with `<math.h>` only: no allocation, no
  recursion, no loop, no global, a fixed number of operations per step;
* `CMakeLists.txt`: the static library `{name}`
  (`add_subdirectory(...)` and `target_link_libraries(app {name})`).

Without CMake: `cc -std=c99 -O2 -c {name}.c`, and link with `-lm`.
Do not build it with `-ffast-math`: the finiteness checks need IEEE
arithmetic{kahan}.

## Use

```c
#include "{name}.h"

static {name}_state ctrl;          /* one per controller */

void setup(void) {{ {name}_init(&ctrl); }}

/* every {N}_TS seconds, from a timer interrupt or a real-time task */
void on_tick(unsigned long k)
{{
    {name}_real x[{N}_N_X], u[{N}_N_U];
    read_sensors(x);              /* x[i]: see {name}.h */
    if ({name}_step(&ctrl, k * {N}_TS, x{yr}, u) != {N}_OK) {{
        /* an input or a result was not finite: u holds the last finite
           command and the estimates did not move */
    }}
    write_actuators(u);
}}
```
"""


# ---------------------------------------------------------------------------
# the step built on this machine and loaded through ctypes

@functools.lru_cache(maxsize=8)
def c_compiler(preferred: str | None = None) -> str | None:
    """The command of the system's C compiler: ``preferred``, ``$CC``, then
    ``cc``, ``gcc``, ``clang``; ``None`` when there is none.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import c_compiler
    >>> c_compiler() is not None  # the path of cc, gcc or clang on this machine
    True
    >>> c_compiler("no-such-compiler") == c_compiler()  # an absent preference falls through
    True
    """
    for candidate in (preferred, os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def shared_library(files: dict[str, str], library: str, *, what: str,
                   flags: tuple[str, ...] | list[str] = COMPILE_FLAGS,
                   include: tuple[str, ...] | list[str] = (),
                   compiler: str | None = None) -> Path:
    """The shared library built from ``files``, once per content, in the cache.

    Parameters
    ----------
    files : dict of str to str
        File name to text; the ``.c`` files are compiled and linked with
        ``-lm``, the others (headers) are beside them.
    library : str
        The library's file name (``libcontroller.so``).
    what : str
        What is built, for the messages (``"the exported controller
        'controller'"``).
    flags : sequence of str, default=COMPILE_FLAGS
    include : sequence of str, default=()
        More include directories.
    compiler : str, optional
        See :func:`c_compiler`.

    Returns
    -------
    pathlib.Path
        The library, under :func:`~hysteresis_ftc.cache.cache_dir`, named by
        the hash of the compiler, the flags and the files.

    Raises
    ------
    CompilerError
        When no compiler is found or it refuses the code.

    Examples
    --------
    >>> import tempfile
    >>> from hysteresis_ftc.codegen import COMPILE_FLAGS, export_c, shared_library
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     export = export_c(paper.closed_loop_case(1), folder, Ts=1e-3)
    >>> files = {name: export.texts[name] for name in ("controller.h", "controller.c")}
    >>> library = shared_library(files, "libcontroller.so", what="the controller",
    ...                          flags=COMPILE_FLAGS)  # built once, then found in the cache
    >>> library.name, library.exists()
    ('libcontroller.so', True)
    """
    cc = c_compiler(compiler)
    if cc is None:
        raise CompilerError(f"No C compiler was found to build {what} (looked for $CC, "
                            "cc, gcc, clang): install one (Debian: apt-get install gcc), "
                            "or pass compiler=.")
    flags = [*flags, *(f"-I{d}" for d in include)]
    digest = hashlib.sha256("\0".join(
        [cc, *flags, *(f"{name}\0{text}" for name, text in files.items())]).encode()
    ).hexdigest()
    out_dir = cache_dir() / "c" / digest[:20]
    lib = out_dir / library
    if lib.exists():
        return lib
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir) as scratch:
        work = Path(scratch)
        for name, text in files.items():
            (work / name).write_text(text)
        tmp_lib = work / lib.name
        cmd = [cc, *flags, "-fPIC", "-shared", "-o", str(tmp_lib),
               *(str(work / name) for name in files if name.endswith(".c")), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise CompilerError(f"{Path(cc).name} refused {what}:\n{proc.stderr.strip()}")
        os.replace(tmp_lib, lib)
    return lib


def _build(export, compiler):
    """The path of the shared library of ``export``'s files (built once)."""
    flags = list(COMPILE_FLAGS) + (["-Wdouble-promotion"] if export.precision == "float"
                                   else [])
    files = {name: export.texts[name] for name in (export.header.name, export.source.name)}
    return shared_library(files, f"lib{export.name}.so", flags=flags, compiler=compiler,
                          what=f"the exported controller {export.name!r}")


class CompiledStep:
    """The exported step, built on this machine and called through ctypes.

    Parameters
    ----------
    export : CExport
    compiler : str, optional
        See :meth:`CExport.load`.

    Attributes
    ----------
    export : CExport
    library : pathlib.Path
        The shared library.
    state : ctypes.Structure
        The ``<name>_state`` this object owns (its fields as in the header).

    Examples
    --------
    >>> import tempfile
    >>> from hysteresis_ftc.codegen import export_c
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     step = export_c(paper.closed_loop_case(1), folder, Ts=1e-3).load()
    >>> step.init()
    >>> status, u = step.step(0.0, [0.3, 0.0])
    >>> a_hat, k_hat = step.estimates()  # one period of the update laws later
    >>> status, round(float(a_hat[0]), 4), round(float(k_hat[0]), 4)
    (0, 1.5006, 0.4017)
    """

    def __init__(self, export: CExport, *, compiler: str | None = None):
        self.export = export
        self.library = _build(export, compiler)
        self._lib = ctypes.CDLL(str(self.library))
        real = ctypes.c_float if export.precision == "float" else ctypes.c_double
        self._real = real
        self._np = np.float32 if export.precision == "float" else np.float64
        fields = state_fields(export.step, export.compensated)
        self.fields = fields
        self.State = type(f"{export.name}_state", (ctypes.Structure,),
                          {"_fields_": [(f.name, real * f.size) for f in fields]})
        self.state = self.State()
        n = export.name
        ptr = ctypes.POINTER(real)
        self._init = getattr(self._lib, f"{n}_init")
        self._init.argtypes, self._init.restype = [ctypes.POINTER(self.State)], None
        self._step = getattr(self._lib, f"{n}_step")
        args = [ctypes.POINTER(self.State), ctypes.c_double, ptr]
        if export.references:
            args.append(ptr)
        self._step.argtypes, self._step.restype = args + [ptr], ctypes.c_int
        self._estimates = getattr(self._lib, f"{n}_estimates")
        self._estimates.argtypes = [ctypes.POINTER(self.State), ptr, ptr]
        self._estimates.restype = None
        self._errors = getattr(self._lib, f"{n}_errors")
        self._errors.argtypes, self._errors.restype = [ctypes.POINTER(self.State), ptr], None
        sizes = export.step.sizes
        self._x = (real * max(1, sizes["x"]))()
        self._yr = (real * max(1, sizes["yr"]))()
        self._u = (real * max(1, sizes["u"]))()
        self._a = (real * max(1, sizes["a_hat"]))()
        self._k = (real * max(1, sizes["k_hat"]))()
        self._z = (real * max(1, sizes["z"]))()
        self.init()

    def init(self) -> None:
        """``<name>_init``: the estimates at their initial values."""
        self._init(ctypes.byref(self.state))

    def step(self, t: float, x: Sequence[float] | np.ndarray,
             yr: Sequence[float] | np.ndarray | None = None) -> tuple[int, np.ndarray]:
        """``<name>_step`` at ``t`` with the measured ``x`` (and ``yr``).

        Returns
        -------
        status : int
            0, or 1 (an input not finite) or 2 (a result not finite).
        u : numpy.ndarray
            The command (the last finite one when ``status`` is not 0).
        """
        sizes = self.export.step.sizes
        for i in range(sizes["x"]):
            self._x[i] = x[i]
        args = [ctypes.byref(self.state), float(t), self._x]
        if self.export.references:
            for i in range(sizes["yr"]):
                self._yr[i] = yr[i]  # type: ignore[index]  # given with references
            args.append(self._yr)
        status = self._step(*args, self._u)
        return int(status), np.array(self._u[:sizes["u"]], dtype=float)

    def estimates(self) -> tuple[np.ndarray, np.ndarray]:
        """``(a_hat, k_hat)`` as arrays, by ``<name>_estimates``."""
        self._estimates(ctypes.byref(self.state), self._a, self._k)
        sizes = self.export.step.sizes
        return (np.array(self._a[:sizes["a_hat"]], dtype=float),
                np.array(self._k[:sizes["k_hat"]], dtype=float))

    def errors(self) -> np.ndarray:
        """The error coordinates ``z`` of the last step, by ``<name>_errors``."""
        self._errors(ctypes.byref(self.state), self._z)
        return np.array(self._z[:self.export.step.sizes["z"]], dtype=float)

    def set_estimates(self, a_hat: Sequence[float] | np.ndarray,
                      k_hat: Sequence[float] | np.ndarray) -> None:
        """Set the estimates in the state (rounded to the precision), with no
        pending compensation."""
        for base, values in (("a_hat", a_hat), ("k_hat", k_hat)):
            if not any(f.name == base for f in self.fields):
                continue
            target = getattr(self.state, base)
            for i, v in enumerate(values):
                target[i] = float(v)
            if self.export.compensated:
                comp = getattr(self.state, f"{base}_c")
                for i in range(len(values)):
                    comp[i] = 0.0

    def snapshot(self) -> bytes:
        """The state's bytes, to :meth:`restore` later (exactly)."""
        return ctypes.string_at(ctypes.addressof(self.state), ctypes.sizeof(self.state))

    def restore(self, data: bytes) -> None:
        """The state from a :meth:`snapshot`."""
        if len(data) != ctypes.sizeof(self.state):
            raise ValueError("a snapshot of another controller's state")
        ctypes.memmove(ctypes.addressof(self.state), data, len(data))

