"""A Model Exchange FMU as a block: a plant modelled in another tool, in a loop of this one.

The FMU's model description says everything a block needs: its continuous
states (the variables whose derivatives ``ModelStructure/Derivatives``
lists), its inputs and outputs (causality), its parameters, and which
states and inputs each output depends on (``dependencies``). The block
evaluates the FMU's own binary through fmpy (the ``fmi`` extra) as a
function of ``(t, x, u)``: each call sets the time, the continuous states
and the inputs and reads the derivatives or the outputs, so the solver
owns the state as for any block. The FMU's time events are found once
(its event iteration from the start) and recorded, so that
:func:`hysteresis_ftc.simulate` integrates across them segment by segment;
an evaluation past an event runs the FMU's event mode there first.
"""

from __future__ import annotations

import atexit
import ctypes
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

from ..declare import Kernel, Stage, attach, check_name, check_real, check_vector, fail
from ..errors import ParameterError

__all__ = ["fmu_block", "MAX_TIME_EVENTS"]

_CALLER = "fmu_block"

#: The most time events a block's FMU may schedule (an FMU whose clock ticks
#: forever cannot be cut into segments ahead of the run).
MAX_TIME_EVENTS = 1000

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)

_EXPECTED_FILE = "an FMU file (a zip archive holding a modelDescription.xml)"


def _fmpy():
    try:
        import fmpy
        import fmpy.fmi2  # noqa: F401
    except ImportError as exc:  # pragma: no cover - the fmi extra is installed in tests
        raise ImportError("fmu_block needs fmpy to load an FMU: pip install "
                          "'hysteresis-ftc[fmi]'") from exc
    return fmpy


def _description(path):
    """The checked model description of the FMU at ``path``."""
    fmpy = _fmpy()
    if not path.is_file() or not zipfile.is_zipfile(path):
        fail(_CALLER, "path", _EXPECTED_FILE, str(path))
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        if "modelDescription.xml" not in names:
            fail(_CALLER, "path", _EXPECTED_FILE, f"{path} (a zip archive without one)")
        try:
            version = ET.fromstring(zf.read("modelDescription.xml")).get("fmiVersion")
        except ET.ParseError as exc:
            raise ParameterError(_CALLER, "path", f"{_EXPECTED_FILE} in XML ({exc})",
                                 str(path)) from exc
    if version != "2.0":
        fail(_CALLER, "path", "an FMI 2.0 FMU", f"{path}, an FMU of FMI version {version}")
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - reported with its cause
        raise ParameterError(_CALLER, "path", f"{_EXPECTED_FILE} that fmpy can read "
                             f"({type(exc).__name__}: {exc})", str(path)) from exc
    if md.modelExchange is None:
        fail(_CALLER, "path", "a Model Exchange FMU (a block's solver integrates its "
             "states)", f"{path}, a Co-Simulation FMU only")
    library = (f"binaries/{fmpy.platform}/{md.modelExchange.modelIdentifier}"
               f"{fmpy.sharedLibraryExtension}")
    if library not in names:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/")
                       and n.count("/") >= 2})
        fail(_CALLER, "path", f"an FMU with a binary for this platform ({library}; "
             "rebuild it from its sources with 'fmpy compile')",
             f"{path}, with binaries for {have or 'no platform'}")
    if md.numberOfEventIndicators:
        fail(_CALLER, "path", "an FMU without state events (simulate integrates across "
             "time events, and cannot locate the zero crossings of event indicators)",
             f"{path}, with {md.numberOfEventIndicators} event indicators")
    return md


@dataclass(frozen=True)
class _Ports:
    """What the model description gives a block: its signals and the FMU's
    value references behind them."""

    states: list            # names
    state_vr: list
    derivative_vr: list
    inputs: list
    input_vr: list
    outputs: list
    output_source: list     # ("x", i), ("dx", i) or ("vr", value reference)
    output_inputs: list     # per output: the indices of the inputs it reads
    parameters: dict        # name -> (value reference, start)


def _ports(md):
    reals = [v for v in md.modelVariables if v.type == "Real"]
    derivatives = [u.variable for u in md.derivatives]
    state_vars = [d.derivative for d in derivatives]
    inputs = [v for v in reals if v.causality == "input"]
    outputs = [u for u in md.outputs]
    state_index = {id(v): i for i, v in enumerate(state_vars)}
    derivative_index = {id(v): i for i, v in enumerate(derivatives)}
    input_index = {id(v): k for k, v in enumerate(inputs)}
    sources, reads = [], []
    for u in outputs:
        v = u.variable
        if id(v) in state_index:
            sources.append(("x", state_index[id(v)]))
        elif id(v) in derivative_index:
            sources.append(("dx", derivative_index[id(v)]))
        else:
            sources.append(("vr", v.valueReference))
        if u.dependencies is None:
            reads.append(tuple(range(len(inputs))))
        else:
            reads.append(tuple(sorted(input_index[id(d)] for d in u.dependencies
                                      if id(d) in input_index)))
    parameters = {v.name: (v.valueReference, float(v.start) if v.start is not None else 0.0)
                  for v in reals if v.causality == "parameter"}
    return _Ports(states=[v.name for v in state_vars],
                  state_vr=[v.valueReference for v in state_vars],
                  derivative_vr=[v.valueReference for v in derivatives],
                  inputs=[v.name for v in inputs], input_vr=[v.valueReference for v in inputs],
                  outputs=[u.variable.name for u in outputs], output_source=sources,
                  output_inputs=reads, parameters=parameters)


class _Instance:
    """One instance of the FMU's binary, evaluated as a function of ``(t, x, u)``.

    The continuous states and the inputs are set at every call, so the
    solver owns them; what the FMU keeps between calls are its discrete
    states, which change only at its time events. The events up to the
    time of a call are run first (``fmi2EnterEventMode`` at each); a call
    earlier than the last event run starts the FMU again from its start.
    """

    def __init__(self, path, md, ports, parameters, name):
        fmpy = _fmpy()
        from fmpy.fmi2 import FMU2Model

        self.ports = ports
        self.parameters = parameters
        self.unzipped = tempfile.mkdtemp(prefix="hysteresis_ftc_fmu_")
        atexit.register(shutil.rmtree, self.unzipped, True)
        fmpy.extract(str(path), self.unzipped)
        self.fmu = FMU2Model(guid=md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=md.modelExchange.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.nx = len(ports.states)
        self.x = np.zeros(self.nx)
        self.dx = np.zeros(self.nx)
        self.events = self._schedule()
        self._start()

    def _start(self):
        """Initialise the FMU at t = 0 with the parameters, in continuous-time mode."""
        fmu = self.fmu
        fmu.setupExperiment(startTime=0.0)
        vrs = [self.ports.parameters[k][0] for k in self.parameters]
        if vrs:
            fmu.setReal(vrs, list(self.parameters.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        nxt = self._iterate()
        fmu.enterContinuousTimeMode()
        self.done = 0          # the events run so far
        self.first = nxt       # the first event after the start, or None
        self.t_last_event = -math.inf

    def _iterate(self):
        """The event iteration in event mode; the next event time, or None."""
        while True:
            needed, terminate, _, _, defined, nxt = self.fmu.newDiscreteStates()
            if terminate:
                raise ValueError("the FMU asked to terminate the simulation at an event")
            if not needed:
                return nxt if defined else None

    def _schedule(self):
        """Every time event of the FMU from its start, found once."""
        self._start()
        events, nxt = [], self.first
        fmu = self.fmu
        while nxt is not None:
            if len(events) >= MAX_TIME_EVENTS:
                fail(_CALLER, "path", f"an FMU with at most {MAX_TIME_EVENTS} time events",
                     "an FMU that schedules more (a clock that ticks forever)")
            events.append(float(nxt))
            fmu.setTime(nxt)
            fmu.enterEventMode()
            following = self._iterate()
            fmu.enterContinuousTimeMode()
            if following is not None and following <= nxt:
                fail(_CALLER, "path", "an FMU whose time events increase",
                     f"an FMU that schedules {following!r} after {nxt!r}")
            nxt = following
        fmu.reset()
        return tuple(events)

    def at(self, t, x, u):
        """Set the time (running the events up to it), the states and the inputs."""
        fmu = self.fmu
        if t < self.t_last_event:
            fmu.reset()
            self._start()
        while self.done < len(self.events) and self.events[self.done] <= t:
            e = self.events[self.done]
            fmu.setTime(e)
            fmu.enterEventMode()
            self._iterate()
            fmu.enterContinuousTimeMode()
            self.done += 1
            self.t_last_event = e
        fmu.setTime(float(t))
        if self.nx:
            self.x[:] = x
            fmu.setContinuousStates(self.x.ctypes.data_as(_DOUBLE_P), self.nx)
        if self.ports.input_vr:
            fmu.setReal(self.ports.input_vr, [float(v) for v in u])

    def derivatives(self, t, x, u):
        self.at(t, x, u)
        if self.nx:
            self.fmu.getDerivatives(self.dx.ctypes.data_as(_DOUBLE_P), self.nx)
        return self.dx.tolist()

    def outputs(self, t, x, u, which):
        """Outputs ``which`` (indices) at ``(t, x, u)``."""
        sources = [self.ports.output_source[k] for k in which]
        self.at(t, x, u)
        dx = None
        if any(kind == "dx" for kind, _ in sources) and self.nx:
            self.fmu.getDerivatives(self.dx.ctypes.data_as(_DOUBLE_P), self.nx)
            dx = self.dx
        vrs = [ref for kind, ref in sources if kind == "vr"]
        read = iter(self.fmu.getReal(vrs)) if vrs else iter(())
        out = []
        for kind, ref in sources:
            if kind == "x":
                out.append(float(x[ref]))
            elif kind == "dx":
                out.append(float(dx[ref]))
            else:
                out.append(next(read))
        return out


def _stages(ports, instance):
    """The outputs grouped by the inputs they read (from ``dependencies``)."""
    groups = {}
    for k, reads in enumerate(ports.output_inputs):
        groups.setdefault(reads, []).append(k)
    stages = []
    for reads, outs in sorted(groups.items()):
        outs = tuple(outs)

        def fn(t, xs, us, _outs=outs):
            return instance.outputs(t, xs, us, _outs)
        stages.append(Stage(outs, reads, fn))
    return tuple(stages)


def _derivative_outputs(ports):
    """The outputs that are the state derivative, in state order, or None."""
    where = {ref: k for k, (kind, ref) in enumerate(ports.output_source) if kind == "dx"}
    hits = [where.get(i) for i in range(len(ports.states))]
    return None if not hits or any(h is None for h in hits) else tuple(hits)


def fmu_block(path: str | os.PathLike[str], *, name: str = "plant",
              parameters: dict[str, float] | None = None,
              x0: Sequence[float] | None = None) -> ct.NonlinearIOSystem:
    """A Model Exchange FMU as a block: its states, inputs and outputs from its model description.

    A plant modelled in another tool (Simulink, OpenModelica, Dymola, any
    FMI 2.0 exporter) becomes the truth in a loop whose controller the
    toolbox designs from its own symbolic model: pass the block as
    ``plant=`` to :func:`hysteresis_ftc.systems.closed_loop` ("design on
    the reduced model, verify on the detailed one"). As a plant the FMU
    must have the plant's ports (:func:`plant`): inputs ``u[0] ..
    u[m-1]``, outputs ``x[0] .. x[rho-1]``, ``y`` and ``x_dot[0] ..
    x_dot[rho-1]`` (with ``xi[i]``, ``xi_dot[i]`` for zero dynamics); its
    outputs' ``dependencies`` in the model description let the loop
    evaluate the outputs that read no input (``x``, ``y``) before the
    command that reads them, and those that do (``x_dot``) after. A loop
    without inputs exported by :func:`hysteresis_ftc.fmi.export_fmu` is a
    block too, and :func:`hysteresis_ftc.simulate` runs it as a system.

    The block evaluates the FMU's binary for this platform through fmpy
    (the ``fmi`` extra): it has no symbolic form, so a loop with it runs on
    the ``"python"`` back end (the ``"input_output_response"`` driver).
    Its time events are recorded (:func:`~hysteresis_ftc.declare.block_info`
    ``.events``), and :func:`hysteresis_ftc.simulate` integrates across
    them; an FMU with state events (event indicators) is refused.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.fmu`` file: FMI 2.0, with Model Exchange and a binary for
        this platform.
    name : str, default="plant"
        The block's name in the interconnection.
    parameters : dict of str to float, optional
        Values of the FMU's parameters by their names in the model
        description (``{"plant.a[0]": 2.5}``), set before its
        initialisation; the others keep their start values.
    x0 : sequence of float, optional
        The initial continuous states (by default their start values).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs, outputs and states named as the FMU's variables.

    Raises
    ------
    ValueError or TypeError
        One clear error each, naming it: a path that is no file, a file that
        is not an FMU, an FMU of another FMI version or kind (Co-Simulation
        only), without a binary for this platform or with state events, a
        parameter name the FMU does not have, a value that is not a finite
        float, an ``x0`` of the wrong size.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from hysteresis_ftc.blocks import fmu_block
    >>> from hysteresis_ftc.fmi import export_fmu
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:  # the build export_fmu's example makes
    ...     fmu = export_fmu(paper.closed_loop_case(3), pathlib.Path(folder) / "case3.fmu")
    ...     block = fmu_block(fmu.path, name="case3")
    >>> block.input_labels, block.output_labels[:3], block.nstates
    ([], ['y', 'y_r', 'e'], 8)
    """
    if not isinstance(path, (str, os.PathLike)):
        fail(_CALLER, "path", "a path (str or os.PathLike) to an FMU", path, TypeError)
    name = check_name(_CALLER, name)
    path = Path(path)
    md = _description(path)
    ports = _ports(md)
    if parameters is None:
        parameters = {}
    if not isinstance(parameters, dict):
        fail(_CALLER, "parameters", "a dict of the FMU's parameter names to floats",
             parameters, TypeError)
    unknown = sorted(str(k) for k in parameters if k not in ports.parameters)
    if unknown:
        known = sorted(ports.parameters)
        shown = ", ".join(known[:12]) + (", ..." if len(known) > 12 else "")
        fail(_CALLER, "parameters", f"a dict whose keys are parameters of the FMU "
             f"({shown or 'it has none'}; unknown: {unknown})", parameters)
    values = {k: check_real(_CALLER, f"parameters[{k!r}]", v) for k, v in parameters.items()}
    instance = _Instance(path, md, ports, values, name)
    nx = len(ports.states)
    if x0 is None:
        starts = {v.name: v.start for v in md.modelVariables}
        initial = np.array([float(starts[s]) if starts[s] is not None else 0.0
                            for s in ports.states])
    else:
        initial = check_vector(_CALLER, "x0", x0, length=nx)

    def update(t, x, u, params):
        return np.array(instance.derivatives(t, x, u))

    every = tuple(range(len(ports.outputs)))

    def output(t, x, u, params):
        return np.array(instance.outputs(t, x, u, every))

    kernel = Kernel(stages=_stages(ports, instance),
                    update=(lambda t, xs, us: instance.derivatives(t, xs, us)) if nx else None,
                    name=name, derivative_outputs=_derivative_outputs(ports))
    sys = ct.nlsys(update if nx else None, output, name=name, inputs=list(ports.inputs),
                   outputs=list(ports.outputs), states=list(ports.states) if nx else None)
    return attach(sys, factory=_CALLER,
                  params=dict(path=str(path), parameters=dict(values),
                              model=md.modelName, guid=md.guid),
                  x0=initial, events=instance.events, kernel=kernel,
                  call=(fmu_block, (path,), dict(name=name, parameters=parameters, x0=initial)))
