"""The digital controller as the variables and C sources of a Co-Simulation FMU.

The controller is the step :func:`hysteresis_ftc.codegen.export_c` prints
(its header and source, unchanged, named ``controller``): at each sampling
instant ``t_k = k Ts`` the command (5)-(11) from the measured signals, then
the estimates one period later (12)-(13). The FMU's inputs are the measured
signals (``x[0]``, ``x[1]``), its outputs the commands (``uc[0]``,
``uc[1]``), then the estimates and the error coordinates after the last
step; ``fmi2DoStep(t, h)`` takes the step at every sampling instant in
``[t, t + h)``, from the inputs as the host set them at ``t``, and holds the
last command (a zero-order hold).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..codegen import export_c
from ._c_api import c_array, co_simulation_source, common_source
from ._description import Variable

__all__ = ["CoSimulation", "co_simulation", "STEP_NAME"]

#: The prefix of the exported step's C names inside the FMU.
STEP_NAME = "controller"


@dataclass(frozen=True)
class CoSimulation:
    """What a Co-Simulation FMU of a loop's controller holds.

    Attributes
    ----------
    variables : list of Variable
    sources : dict
        File name to text: the step's header and source (as
        :func:`~hysteresis_ftc.codegen.export_c` writes them) and the FMI
        functions.
    Ts : float
    description : str
    """

    variables: list
    sources: dict
    Ts: float
    description: str


def co_simulation(loop, *, Ts: float, guid: str, banner: str, directory) -> CoSimulation:
    """The variables and C sources of the Co-Simulation FMU of ``loop``'s controller.

    ``directory`` is a scratch directory for :func:`export_c`'s files.
    """
    export = export_c(loop, directory, Ts=Ts, name=STEP_NAME)
    step = export.step
    n_in, n_u = len(export.inputs), len(export.outputs)
    n_a, n_k = export.estimates["a_hat"], export.estimates["k_hat"]
    n_z = len(export.errors)
    vr_out = n_in
    outs = [(name, f"the command {name} (5)-(11), held since the last sampling instant",
             0.0) for name in export.outputs]
    outs += [(q.name, f"the estimate {q.name} after the last sampling instant (12)-(13)",
              v) for q, v in zip(step.estimates, step.initial)]
    outs += [(name, f"the error coordinate {name} (5) at the last sampling instant", 0.0)
             for name in export.errors]
    variables = [Variable(name, i, "input", "continuous", start=0.0,
                          description=f"the measured signal {name}")
                 for i, name in enumerate(export.inputs)]
    variables += [Variable(name, vr_out + k, "output", "discrete", start=start,
                           description=doc) for k, (name, doc, start) in enumerate(outs)]
    vr_ts = vr_out + len(outs)
    variables.append(Variable("Ts", vr_ts, "local", "constant", start=export.Ts,
                              description="the sample period, s (the step is printed "
                                          "for it)"))
    tables = "\n".join([
        f"#define N_IN {n_in}", f"#define N_OUT {len(outs)}", f"#define VR_OUT {vr_out}u",
        f"#define VR_TS {vr_ts}u", f'#define GUID "{guid}"',
        "/* an instant within 1e-9 periods of a step's end belongs to the next step */",
        "#define INSTANT_TOLERANCE 1e-9",
        c_array("double", "IN_START", [0.0] * n_in),
        c_array("double", "OUT_START", [v for _, _, v in outs])])
    fields = [f"{STEP_NAME}_state ctrl;", "long k_next;", "double in[N_IN > 0 ? N_IN : 1];",
              "double out[N_OUT];"]
    text = "\n".join([banner, "#include <math.h>", "#include <string.h>", "",
                      '#include "fmi2Functions.h"', f'#include "{STEP_NAME}.h"', "",
                      tables, common_source(kind="co-simulation", fields=fields),
                      co_simulation_source(STEP_NAME, n_a, n_k, n_z)])
    sources = {export.header.name: export.texts[export.header.name],
               export.source.name: export.texts[export.source.name], "fmu.c": text}
    return CoSimulation(variables=variables, sources=sources, Ts=export.Ts,
                        description=f"the digital controller of {loop.name} at Ts = "
                                    f"{export.Ts!r} s: {n_in} measured signals in, "
                                    f"{n_u} commands out")
