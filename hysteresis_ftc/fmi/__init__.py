"""FMUs: a loop or its controller for Simulink, OpenModelica and every FMI tool.

:func:`export_fmu` writes a continuous loop of
:func:`hysteresis_ftc.systems.closed_loop` (or one block, the plant) as an
FMI 2.0 Model Exchange FMU, and the loop's digital controller (the step of
:func:`hysteresis_ftc.codegen.export_c`) as a Co-Simulation FMU, each with
its C sources and a binary for this platform (:class:`FMUExport`). The
other direction, an FMU as a block of a loop ("design on the reduced model,
verify on the detailed one"), is :func:`hysteresis_ftc.blocks.fmu_block`.
The FMI page of the user guide says what is tunable, how events are
handled, and how to rebuild an FMU for another platform.

fmpy (the ``fmi`` extra) provides the FMI headers the sources include.
"""

from ._description import FMI_VERSIONS as FMI_VERSIONS, KINDS as KINDS, Variable as Variable
from ._export import FMUExport as FMUExport, export_fmu as export_fmu, fmi_headers as fmi_headers

__all__ = ["export_fmu", "FMUExport", "Variable", "KINDS", "FMI_VERSIONS", "fmi_headers"]
