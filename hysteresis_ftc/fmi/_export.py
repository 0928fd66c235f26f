"""Write a loop, a block or a controller as an FMU: :func:`export_fmu`.

An FMU is a zip archive: ``modelDescription.xml`` (the variables, see
:mod:`~hysteresis_ftc.fmi._description`), ``sources/`` (the C that any tool
compiles for its platform, with the FMI 2.0 headers fmpy ships) and
``binaries/<platform>/<model identifier>.so`` (built here by the system's C
compiler, with every warning an error). The archive is written to a
temporary file beside the target and renamed in place: a path holds the
whole FMU or what it held before.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

import control as ct

from ..codegen import COMPILE_FLAGS, shared_library
from ..declare import check_real, fail
from ..errors import ParameterError
from ._co_simulation import co_simulation
from ._description import FMI_VERSIONS, KINDS, Variable, model_description
from ._model_exchange import model_exchange

__all__ = ["export_fmu", "FMUExport", "fmi_headers"]

_CALLER = "export_fmu"
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,62}$")
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def _fmpy():
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - the fmi extra is installed in tests
        raise ImportError("export_fmu needs fmpy (its FMI headers and platform names): "
                          "pip install 'hysteresis-ftc[fmi]'") from exc
    return fmpy


def fmi_headers() -> Path:
    """The directory of the FMI 2.0 headers fmpy ships (``fmi2Functions.h``).

    Examples
    --------
    >>> from hysteresis_ftc.fmi import fmi_headers
    >>> (fmi_headers() / "fmi2Functions.h").exists()
    True
    """
    return Path(_fmpy().__file__).parent / "c-code"


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hysteresis-ftc")
    except PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class FMUExport:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    path : pathlib.Path
        The FMU.
    kind : {"model-exchange", "co-simulation"}
    fmi_version : str
    identifier : str
        The model identifier: the shared library's name (and the file's stem).
    guid : str
    variables : tuple of Variable
        Every variable of the model description, in order.
    outputs : tuple of str
        The outputs' names in the order the model structure lists them: the
        system's order of outputs (``y``, ``y_r``, ``e``, ... for a loop;
        ``x[0]``, ``x[1]``, ``y``, ``x_dot[0]``, ``x_dot[1]`` for the plant).
    platform : str
        The ``binaries/`` folder of the binary built here (``linux64``).
    events : tuple of float
        The time events at the start values (Model Exchange).
    Ts : float or None
        The sample period (Co-Simulation).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from hysteresis_ftc.fmi import export_fmu
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:  # the same build as export_fmu's example
    ...     out = export_fmu(paper.closed_loop_case(3), pathlib.Path(folder) / "case3.fmu")
    >>> out.kind, out.fmi_version, out.identifier, out.platform
    ('model-exchange', '2.0', 'case3', 'linux64')
    >>> out.names("parameter")[:3], len(out.variables)
    (['plant.a[0]', 'plant.b[0]', 'plant.b[1]'], 71)
    """

    path: Path
    kind: str
    fmi_version: str
    identifier: str
    guid: str
    variables: tuple[Variable, ...]
    outputs: tuple[str, ...]
    platform: str
    events: tuple[float, ...] = ()
    Ts: float | None = None

    def names(self, causality: str) -> list[str]:
        """The names of the variables of ``causality`` (``"parameter"``,
        ``"input"``, ``"output"``, ``"local"``), in order."""
        return [v.name for v in self.variables if v.causality == causality]

    @property
    def states(self) -> list[str]:
        """The continuous states' names, in order."""
        return [v.derivative_of for v in self.variables if v.derivative_of is not None]


def export_fmu(system: ct.NonlinearIOSystem, path: str | os.PathLike[str], *,
               kind: str = "model-exchange", fmi_version: str = "2.0",
               Ts: float | None = None) -> FMUExport:
    """Write ``system`` as an FMI 2.0 FMU, with its C sources and a binary for this platform.

    ``kind="model-exchange"`` exports a continuous loop from
    :func:`hysteresis_ftc.systems.closed_loop` (plant, actuators of any
    model without a memory, failure switches, controller, update laws,
    lag), or one block with inputs (the plant, for a tool to close the loop
    around): its equations are the loop's own pass, printed in C by the
    printer of the C export (:func:`hysteresis_ftc.codegen.loop_source_c`).
    The FMU's continuous states are named as the loop's states, its
    outputs as the loop's outputs (``y``, ``y_r``, ``e``, ``u[0]``, ...),
    its parameters ``<block>.<parameter>`` (``controller.c1``,
    ``adaptation.Gamma[0,0]``, ``actuator1.chi1``, ``failure2.start[0]``,
    ``failure2.u_k[0]``), all tunable except the failure instants, which
    are fixed: the FMU schedules its time events from them.

    ``kind="co-simulation"`` exports the loop's digital controller, the step
    of :func:`hysteresis_ftc.codegen.export_c` at the period ``Ts``: inputs
    the measured signals (``x[0]``, ...), outputs the commands (``uc[0]``,
    ...) and, after each step, the estimates and the error coordinates;
    ``fmi2DoStep(t, h)`` takes the step at every sampling instant in
    ``[t, t + h)`` from the inputs as set at ``t``, and holds the last command.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A loop from :func:`~hysteresis_ftc.systems.closed_loop`, or (Model
        Exchange) one block with inputs, such as
        :func:`hysteresis_ftc.blocks.plant`.
    path : str or os.PathLike
        The FMU to write, ending in ``.fmu``; its stem is the model
        identifier (a C identifier: letters, digits, ``_``). Its directory
        must exist. A file there is replaced, atomically.
    kind : {"model-exchange", "co-simulation"}, default="model-exchange"
    fmi_version : {"2.0"}, default="2.0"
    Ts : float, > 0, optional
        The sample period of the controller; required with
        ``kind="co-simulation"``, refused with ``"model-exchange"``.

    Returns
    -------
    FMUExport

    Raises
    ------
    ValueError or TypeError
        One clear error for a bad argument, naming it: an unknown ``kind``
        or ``fmi_version``, a ``Ts`` missing, given with Model Exchange or
        not a float > 0, a ``path`` that does not end in ``.fmu``, whose
        stem is not an identifier, or that cannot be written, a loop with a
        block that has no symbolic form or a memory (naming the block and
        why). Nothing is written then.
    CompilerError
        When no C compiler is found or it refuses the code.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from hysteresis_ftc.fmi import export_fmu
    >>> from hysteresis_ftc.systems import paper
    >>> out = export_fmu(paper.closed_loop_case(3),
    ...                  pathlib.Path(tempfile.mkdtemp()) / "case3.fmu")
    >>> out.outputs[:4], out.events
    (('y', 'y_r', 'e', 'x[0]'), (3.0, 6.0))
    """
    if not isinstance(kind, str) or kind not in KINDS:
        fail(_CALLER, "kind", f"one of {list(KINDS)}", kind)
    if not isinstance(fmi_version, str) or fmi_version not in FMI_VERSIONS:
        fail(_CALLER, "fmi_version", f"one of {list(FMI_VERSIONS)} (FMI 3.0 is not "
             "written yet)", fmi_version)
    if not isinstance(system, ct.NonlinearIOSystem):
        fail(_CALLER, "system", "a control.NonlinearIOSystem (a loop from "
             "systems.closed_loop, or a block)", system, TypeError)
    if kind == "co-simulation":
        if Ts is None:
            fail(_CALLER, "Ts", "the sample period (a float > 0) with "
                 "kind='co-simulation'", Ts)
        Ts = check_real(_CALLER, "Ts", Ts, low=0.0, closed="neither")
        if not isinstance(system, ct.InterconnectedSystem) or system.ninputs:
            fail(_CALLER, "system", "a loop from systems.closed_loop with "
                 "kind='co-simulation' (its controller is exported)", system)
    elif Ts is not None:
        fail(_CALLER, "Ts", "None with kind='model-exchange' (a continuous loop has no "
             "sample period)", Ts)
    target = _check_path(path)
    identifier = target.stem
    fmpy = _fmpy()
    platform = fmpy.platform  # the FMI 2.0 name of this platform's binaries/ folder
    tool = f"hysteresis_ftc {_version()} (hysteresis_ftc.fmi.export_fmu)"
    banner = (f"/*\n * {identifier}: an FMI 2.0 {kind} FMU, generated by {tool}.\n"
              " * Equation numbers are the paper's (the documentation's Theory page).\n"
              " * Generated code: export again rather than edit it.\n */\n")
    placeholder = "@GUID@"
    with tempfile.TemporaryDirectory(prefix="hysteresis_ftc_fmu_") as scratch:
        work = Path(scratch)
        if kind == "model-exchange":
            me = model_exchange(system, caller=_CALLER, guid=placeholder, banner=banner)
            variables, sources, events = me.variables, {"fmu.c": me.source}, me.events
            order = me.outputs
            what, experiment = me.description, {"startTime": 0.0, "stopTime": 10.0}
        else:
            assert Ts is not None  # checked above
            cs = co_simulation(system, Ts=Ts, guid=placeholder, banner=banner,
                               directory=work / "step")
            variables, sources, events = cs.variables, cs.sources, ()
            order = None
            what = cs.description
            experiment = {"startTime": 0.0, "stopTime": 10.0, "stepSize": cs.Ts}
        compiled = [name for name in sources if name.endswith(".c")]
        xml = model_description(
            model_name=system.name, identifier=identifier, guid=placeholder, kind=kind,
            variables=variables, description=what, tool=tool, source_files=compiled,
            default_experiment=experiment, output_order=order)
        digest = hashlib.sha256("\0".join([xml, *sources.values()]).encode()).hexdigest()
        guid = "{" + str(uuid.UUID(digest[:32])) + "}"
        xml = xml.replace(placeholder, guid)
        sources = {k: v.replace(placeholder, guid) for k, v in sources.items()}
        binary = _build(identifier, sources)
        files = {"modelDescription.xml": xml.encode()}
        files.update({f"sources/{k}": v.encode() for k, v in sources.items()})
        files.update({f"sources/{h}": (fmi_headers() / h).read_bytes() for h in _HEADERS})
        files[f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"] = (
            binary.read_bytes())
        _write_zip(target, files)
    return FMUExport(path=target, kind=kind, fmi_version=fmi_version, identifier=identifier,
                     guid=guid, variables=tuple(variables),
                     outputs=tuple(order or [v.name for v in variables
                                             if v.causality == "output"]),
                     platform=platform,
                     events=tuple(events), Ts=Ts)


def _check_path(path: object) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        fail(_CALLER, "path", "a path (str or os.PathLike) ending in '.fmu'", path,
             TypeError)
    path = Path(path)
    if path.suffix != ".fmu":
        fail(_CALLER, "path", "a path ending in '.fmu'", str(path))
    if not _IDENTIFIER.match(path.stem):
        fail(_CALLER, "path", "a file name whose stem is a C identifier (letters, digits "
             "and '_', not starting with a digit: it names the FMU's library)", str(path))
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        why = "does not exist" if not parent.exists() else (
            "is not a directory" if not parent.is_dir() else "cannot be written")
        raise ParameterError(_CALLER, "path", f"a file in a directory that can be written "
                             f"({parent} {why})", str(path))
    if path.is_dir():
        raise ParameterError(_CALLER, "path", "a file, not a directory", str(path))
    return path


def _build(identifier, sources):
    """The shared library of ``sources``, built once per source in the cache:
    hidden symbols but the FMI functions (``FMI2_Export``)."""
    return shared_library(sources, f"{identifier}.so", what=f"the FMU's sources ({identifier})",
                          flags=[*COMPILE_FLAGS, "-fvisibility=hidden"],
                          include=[str(fmi_headers())])


def _write_zip(path, files):
    """The archive of ``files`` at ``path``, atomically (a temporary file
    beside it, renamed in place)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data in files.items():
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise



