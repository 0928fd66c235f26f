"""The model description of an exported FMU: its variables and ``modelDescription.xml``.

An FMU says what it holds in one XML file (FMI 2.0, section 2.2): its
variables, each with a value reference (the number the C functions are
called with), a causality (parameter, input, output, local), a variability
(fixed, tunable, discrete, continuous) and a start value, and the model's
structure (which variables are outputs, which are the state derivatives,
what must be computed at initialisation). :class:`Variable` is one entry;
:func:`model_description` writes the file from them.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

__all__ = ["Variable", "model_description", "KINDS", "FMI_VERSIONS"]

#: The kinds of FMU :func:`~hysteresis_ftc.fmi.export_fmu` writes.
KINDS = ("model-exchange", "co-simulation")

#: The FMI versions it writes.
FMI_VERSIONS = ("2.0",)


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU (all of them ``Real``).

    Attributes
    ----------
    name : str
        Its name, in the structured naming convention (``plant_x[0]``,
        ``der(plant_x[0])``, ``controller.c1``).
    vr : int
        Its value reference.
    causality : {"parameter", "input", "output", "local"}
    variability : {"constant", "fixed", "tunable", "discrete", "continuous"}
    start : float or None
        Its start value (``initial="exact"``), or ``None`` for a value the
        FMU calculates (``initial="calculated"``; inputs always have one).
    description : str
    derivative_of : str or None
        For a state derivative, the name of its state; the model
        description's ``derivative`` attribute (the state's 1-based index
        among the variables) is written from it.
    dependencies : tuple of str or None
        For an output: the names of the inputs and states it depends on
        (``None``: all of them, which FMI assumes when nothing is said).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from hysteresis_ftc.fmi import export_fmu
    >>> from hysteresis_ftc.systems import paper
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = export_fmu(paper.closed_loop_case(3), pathlib.Path(folder) / "case3.fmu")
    >>> derivative = next(v for v in out.variables if v.derivative_of is not None)
    >>> derivative.name, derivative.derivative_of, derivative.causality
    ('der(plant_x[0])', 'plant_x[0]', 'local')
    """

    name: str
    vr: int
    causality: str
    variability: str
    start: float | None = None
    description: str = ""
    derivative_of: str | None = None
    dependencies: tuple[str, ...] | None = None


def _number(value: float) -> str:
    """``value`` as an XML Schema double that reads back exactly."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


def model_description(*, model_name: str, identifier: str, guid: str, kind: str,
                      variables: list[Variable], description: str, tool: str,
                      source_files: list[str], n_event_indicators: int = 0,
                      default_experiment: dict[str, float] | None = None,
                      output_order: list[str] | None = None) -> str:
    """The text of ``modelDescription.xml`` (FMI 2.0) for ``variables``.

    Parameters
    ----------
    model_name, identifier, guid : str
        The model's name, its model identifier (the name of the shared
        library and the prefix of source builds) and its GUID.
    kind : {"model-exchange", "co-simulation"}
    variables : list of Variable
        In the order they are listed (their 1-based positions are the
        indices the model structure refers to).
    description, tool : str
    source_files : list of str
        The C sources under ``sources/`` a tool compiles to rebuild the FMU.
    n_event_indicators : int, default=0
    default_experiment : dict, optional
        ``startTime``, ``stopTime``, ``stepSize``, ``tolerance``.
    output_order : list of str, optional
        The outputs' names in the order ``ModelStructure/Outputs`` lists
        them (the system's order of outputs, which an importer such as
        :func:`~hysteresis_ftc.blocks.fmu_block` keeps); by default the
        variables' order.

    Returns
    -------
    str
    """
    index = {v.name: k + 1 for k, v in enumerate(variables)}
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid,
        "description": description, "generationTool": tool,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": str(n_event_indicators)})
    if kind == "model-exchange":
        interface = ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": identifier, "completedIntegratorStepNotNeeded": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true"})
    else:
        interface = ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": identifier,
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true"})
    files = ET.SubElement(interface, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "Warnings: a step whose input or result is "
                        "not finite"), ("logStatusError", "Errors: a call in the wrong "
                                                          "state, a bad value reference")):
        ET.SubElement(categories, "Category", {"name": name, "description": text})
    if default_experiment:
        ET.SubElement(root, "DefaultExperiment",
                      {k: _number(v) for k, v in default_experiment.items()})
    model_variables = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.causality not in ("input",) and v.variability != "constant":
            attrs["initial"] = "exact" if v.start is not None else "calculated"
        if v.variability == "constant":
            attrs.pop("initial", None)
        scalar = ET.SubElement(model_variables, "ScalarVariable", attrs)
        real = {}
        if v.start is not None:
            real["start"] = _number(v.start)
        if v.derivative_of is not None:
            real["derivative"] = str(index[v.derivative_of])
        ET.SubElement(scalar, "Real", real)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    if output_order is not None:
        rank = {name: k for k, name in enumerate(output_order)}
        outputs.sort(key=lambda v: rank[v.name])
    derivatives = [v for v in variables if v.derivative_of is not None]
    if outputs:
        group = ET.SubElement(structure, "Outputs")
        for v in outputs:
            ET.SubElement(group, "Unknown", _unknown(v, index))
    if derivatives:
        group = ET.SubElement(structure, "Derivatives")
        for v in derivatives:
            ET.SubElement(group, "Unknown", _unknown(v, index))
    initial = sorted({index[v.name] for v in outputs + derivatives if v.start is None})
    if initial:
        group = ET.SubElement(structure, "InitialUnknowns")
        for k in initial:  # depending on every known (nothing said)
            ET.SubElement(group, "Unknown", {"index": str(k)})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(
        root, encoding="unicode") + "\n"


def _unknown(variable, index):
    attrs = {"index": str(index[variable.name])}
    if variable.dependencies is not None:
        attrs["dependencies"] = " ".join(str(k) for k in
                                         sorted(index[d] for d in variable.dependencies))
    return attrs
