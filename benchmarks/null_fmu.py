"""A null FMI 2.0 co-simulation FMU in C, to measure a master's own cost per FMU step.

One Real input ``u`` (value reference 0) and one Real output ``y`` (1); ``fmi2DoStep`` sets y = u + 1 and advances
time, nothing else (no checks, no logging), so two instances coupled both ways count the macro steps and prove
that values were passed. The instance life cycle, get/set and FMU state come from the vendor robots' FMI 2.0 glue
(``tests/vendor/fmi2_glue.h``); compiled with gcc against fmpy's FMI headers like ``tests/vendor/build.py``.
``build(out_dir) -> Path`` of ``NullFMU.fmu``.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import zipfile
from pathlib import Path

import _common as C

NAME = "NullFMU"
GUID = "{7e1f0c2a-0b1e-4c55-9f00-eec051a00001}"

SOURCE = r"""
#include <math.h>
#define MODEL_GUID "%(guid)s"
#define MODEL_FMI2_TYPE fmi2CoSimulation
typedef struct { double u, y; } Model;
#include "fmi2_glue.h"

static void model_reset(Model *m) { m->u = 0.0; m->y = 0.0; }
static const char *model_check(Model *m, double t) { (void)m; (void)t; return NULL; }
static int model_get_real(Model *m, double t, fmi2ValueReference vr, double *v) {
    (void)t;
    if (vr == 0) { *v = m->u; return 1; }
    if (vr == 1) { *v = m->y; return 1; }
    return 0;
}
static int model_set_real(Model *m, Phase ph, fmi2ValueReference vr, double v, const char **why) {
    (void)ph;
    if (vr == 0) { m->u = v; return 1; }
    *why = "only u can be set";
    return 0;
}
static int model_get_int(Model *m, fmi2ValueReference vr, int *v) { (void)m; (void)vr; (void)v; return 0; }
static int model_set_int(Model *m, Phase ph, fmi2ValueReference vr, int v, const char **why) {
    (void)m; (void)ph; (void)vr; (void)v; (void)why; return 0;
}
static int model_get_bool(Model *m, fmi2ValueReference vr, int *v) { (void)m; (void)vr; (void)v; return 0; }
static int model_set_bool(Model *m, Phase ph, fmi2ValueReference vr, int v, const char **why) {
    (void)m; (void)ph; (void)vr; (void)v; (void)why; return 0;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *i = (Instance *)c;
    (void)noSetPrior;
    i->m.y = i->m.u + 1.0;
    i->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return fail((Instance *)c, "%%s", "fmi2SetRealInputDerivatives: canInterpolateInputs is false");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    return fail((Instance *)c, "%%s", "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fail((Instance *)c, "%%s", "fmi2CancelStep: no async steps"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k; (void)c; *v = fmi2OK; return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Instance *i = (Instance *)c;
    if (k == fmi2LastSuccessfulTime) { *v = i->time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c;
    if (k == fmi2Terminated) { *v = fmi2False; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
"""

XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="%(name)s" guid="%(guid)s" generationTool="gcc"
  description="null co-simulation FMU: y = u + 1 per step, nothing else (benchmarks/null_fmu.py)"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="%(name)s" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact">
      <Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def build(out_dir: str | Path | None = None) -> Path:
    """Compile and zip the null FMU into ``out_dir`` (default: a temporary folder); the .fmu path."""
    import fmpy

    out = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="eecosim-nullfmu-"))
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="nullfmu-build-"))
    src = work / f"{NAME}.c"
    src.write_text(SOURCE % {"guid": GUID})
    so = work / f"{NAME}.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    glue = C.SRC / "tests" / "vendor"
    cmd = [os.environ.get("CC", "gcc"), "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wno-unused-function",
           f"-I{headers}", f"-I{glue}", "-o", str(so), str(src)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(f"compiling the null FMU failed ({' '.join(cmd)}):\n{proc.stderr}")
    fmu = out / f"{NAME}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", XML % {"name": NAME, "guid": GUID})
        z.write(so, f"binaries/linux64/{NAME}.so")
        z.write(src, f"sources/{NAME}.c")
    return fmu


if __name__ == "__main__":
    print(build())
