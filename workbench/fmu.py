"""FMI 2.0 FMUs (Co-Simulation; and Model Exchange for continuous systems), built from the generated C code.

:func:`export_fmu` writes one ``.fmu`` (a zip) holding ``modelDescription.xml``, the C sources
(CasADi's generated code for one communication step and for the recorded outputs, and this
module's FMI wrapper) and ``binaries/linux64/<model>.so`` compiled from them. No Python is
needed to run it. What it contains:

* **Parameters** (causality ``parameter``, variability ``fixed``): every parameter of the
  system under its qualified name (with :data:`PARAMETER_SUFFIX` where an output has the same
  name) and SI unit, start value the system's default (or the
  override given). Derived parameters (:class:`~workbench.system.System`'s ``derived``) are
  not among them: they are expressions of the others inside the equations, so they follow
  their sources in the FMU as in the workbench.
* **Inputs** (causality ``input``): the system's external inputs, held over each
  communication step (the value set before ``fmi2DoStep`` acts on (t, t + h]), as in every
  workbench run.
* **Outputs** (causality ``output``): the recorded channels (states and the chosen outputs),
  with their units.
* **Stepping**: the compiled fixed-step path of the workbench (classical RK4, ``substeps``
  steps of the ODE per communication step of ``1/fs``; the algebraic variables eliminated),
  so the communication step is fixed: ``fmi2DoStep`` accepts a whole multiple of it.
* **Digital control** (a system the workbench runs with ``Sampled``): one communication step
  is one control period, stepped by the sampled backend's period function (controllers
  sampled, commands held with their delay, the plant by RK4 in between); the FMU's state
  holds the holds' pending commands beside the states, and its inputs are the external ones.
* **Start state**: the system's start values at the export's parameter values (a start value
  that names a parameter follows it only if that parameter is left at its exported value).

* **Model Exchange** (continuous systems): the same FMU also exposes the ODE form: the states
  (the outputs of the same names, in physical units, their scales as nominal values) and
  ``der(<state>)``, for the importing tool's own integrator. No event indicators: a contact or
  backlash switch inside the equations is left to that integrator's step control.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

import casadi as ca
import numpy as np

from workbench.compile_cache import resolve_compiler
from workbench.errors import InputError, WorkbenchError
from workbench.solvers.base import output_selection
from workbench.solvers.fixed_step import RK4, ode_functions, rk4_steps
from workbench.solvers.sampled import Sampled, SampledLayout, external_rows, period_function
from workbench.system import System

WRAPPER = Path(__file__).with_name("fmu_wrapper.c")
"""The FMI 2.0 Co-Simulation wrapper (C) compiled into every FMU."""


def compiler() -> str:
    """The C compiler of the compiled runs (:func:`workbench.compile_cache.resolve_compiler`: ``$CC``, else ``cc``
    or ``gcc``).

    Raises
    ------
    InputError
        ``CC`` if ``$CC`` names no program, or no compiler is found.
    """
    found = resolve_compiler()
    if not found:
        raise InputError("CC", "no C compiler found (cc, gcc); an FMU is compiled C: set $CC or install one")
    return found


def step_functions(system: System, dt: float, substeps: int, y_index: list[int]) -> list[ca.Function]:
    """A continuous system: ``wb_step(x, t, p, u) -> (x_next, y_next)`` (``substeps`` RK4 steps over ``dt``, the
    recorded outputs at t + dt), ``wb_outputs(x, t, p, u) -> y`` (at the start) and, for Model Exchange,
    ``wb_rhs(x, t, p, u) -> dx/dt`` of the scaled states, as SX functions."""
    f, y = ode_functions(system, y_index)
    sizes = (("x", system.x.numel()), ("t", 1), ("p", system.p.numel()), ("u", system.u.numel()))
    x, t, p, u = (ca.SX.sym(n, k) for n, k in sizes)
    x_next = rk4_steps(f, t, x, p, u, dt / substeps, substeps)
    step = ca.Function("wb_step", [x, t, p, u], [x_next, y(t + dt, x_next, p, u)])
    outputs = ca.Function("wb_outputs", [x, t, p, u], [y(t, x, p, u)])
    rhs = ca.Function("wb_rhs", [x, t, p, u], [f(t, x, p, u)])  # Model Exchange: dx/dt of the scaled states
    return [step, outputs, rhs]


def sampled_step_functions(system: System, opts: Sampled, substeps: int, y_index: list[int]) -> list[ca.Function]:
    """A system with digital control: one control period is one communication step. The FMU's state is
    ``[x; pending]`` (the plant's and controllers' states, and the commands the holds apply next), its
    inputs the external ones: ``wb_step(xp, t, p, u_ext) -> (xp_next, y_next)`` is
    :func:`~workbench.solvers.sampled.period_function` with one output sample per period, and
    ``wb_outputs(xp, t, p, u_ext) -> y`` the outputs with the holds' values applied."""
    lay = SampledLayout(system)
    Ts = 1.0 / opts.rate
    period = period_function(system, lay, Ts, 1, substeps, opts.delay, y_index)
    nx, nh, ne = len(system.x_names), len(lay.holds), len(lay.iu_ext)
    XP, T, P, U = ca.MX.sym("xp", nx + nh), ca.MX.sym("t"), ca.MX.sym("p", system.p.numel()), ca.MX.sym("u", ne)
    x, pending = XP[:nx], XP[nx:]
    u_pad = U if ne else ca.MX.zeros(external_rows(0), 1)
    x_next, pending_next, _, Y = period(x, pending, T, P, u_pad)
    step = ca.Function("wb_step", [XP, T, P, U], [ca.vertcat(x_next, pending_next), Y[:, 0]])
    _, y = ode_functions(system, y_index)
    outputs = ca.Function("wb_outputs", [XP, T, P, U], [y(T, x, P, lay.u_full(U, pending))])
    return [step, outputs]


PARAMETER_SUFFIX = " (parameter)"
"""Appended to a parameter's name where an input or output has the same name (a motion target's ``speed``
parameter beside the body's ``speed`` output): FMI names must be unique."""


def fmu_parameter_name(name: str, taken: set[str]) -> str:
    """The FMU name of parameter ``name``: itself, or with :data:`PARAMETER_SUFFIX` if an input or output has it."""
    return name + PARAMETER_SUFFIX if name in taken else name


def model_description(
    name: str,
    guid: str,
    system: System,
    p: np.ndarray,
    inputs: list[str],
    y_index: list[int],
    dt: float,
    t_end: float,
    x0: np.ndarray | None = None,
) -> str:
    """``modelDescription.xml`` (FMI 2.0) of the exported system: Co-Simulation, and Model Exchange where ``x0``
    (the physical start state of a continuous system) is given: its states are then the outputs of the same
    names (initial exact) with ``der(<state>)`` beside them."""
    u_signals = [system.u_signals[system.u_names.index(n)] for n in inputs]
    units = sorted({s.unit for s in [*system.p_signals, *u_signals, *(system.y_signals[j] for j in y_index)] if s.unit})
    rows, outputs = [], []
    vr = 0
    taken = set(inputs) | {system.y_names[j] for j in y_index}
    for i, (pn, sig) in enumerate(zip(system.p_names, system.p_signals)):
        rows.append(
            (vr, fmu_parameter_name(pn, taken), "parameter", "fixed", "", sig.unit, f' start="{float(p[i])!r}"')
        )
        vr += 1
    for un, sig in zip(inputs, u_signals):
        u_start = float(system.u_default[system.u_names.index(un)])
        rows.append((vr, un, "input", "continuous", "", sig.unit, f' start="{u_start!r}"'))
        vr += 1
    state_row: dict[str, int] = {}
    for j in y_index:
        sig, yn = system.y_signals[j], system.y_names[j]
        if x0 is not None and yn in system.x_names:
            start = f' start="{float(x0[system.x_names.index(yn)])!r}"'
            rows.append((vr, yn, "output", "continuous", ' initial="exact"', sig.unit, start))
            state_row[yn] = len(rows)
        else:
            rows.append((vr, yn, "output", "continuous", "", sig.unit, ""))
        outputs.append(len(rows))
        vr += 1
    derivatives = []
    if x0 is not None:
        for xn in system.x_names:
            rows.append((vr, f"der({xn})", "local", "continuous", "", "", f' derivative="{state_row[xn]}"'))
            derivatives.append(len(rows))
            vr += 1
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{escape(name)}" guid="{{{guid}}}" '
        f'description="{escape(system.name)} (drivetrain-workbench)" generationTool="drivetrain-workbench" '
        f'variableNamingConvention="flat" numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{escape(name)}" canHandleVariableCommunicationStepSize="false" '
        'canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"/>',
    ]
    if x0 is not None:
        lines.append(
            f'  <ModelExchange modelIdentifier="{escape(name)}" canBeInstantiatedOnlyOncePerProcess="false" '
            'canNotUseMemoryManagementFunctions="true"/>'
        )
    if units:
        lines.append("  <UnitDefinitions>")
        lines += [f'    <Unit name="{escape(u)}"/>' for u in units]
        lines.append("  </UnitDefinitions>")
    lines.append(f'  <DefaultExperiment startTime="0.0" stopTime="{t_end!r}" stepSize="{dt!r}"/>')
    lines.append("  <ModelVariables>")
    for vr_, n, causality, variability, initial, unit, start in rows:
        unit_attr = f' unit="{escape(unit)}"' if unit else ""
        lines.append(
            f'    <ScalarVariable name="{escape(n)}" valueReference="{vr_}" causality="{causality}" '
            f'variability="{variability}"{initial}><Real{unit_attr}{start}/></ScalarVariable>'
        )
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    if outputs:
        lines.append("    <Outputs>")
        lines += [f'      <Unknown index="{k}"/>' for k in outputs]
        lines.append("    </Outputs>")
    if derivatives:
        lines.append("    <Derivatives>")
        lines += [f'      <Unknown index="{k}"/>' for k in derivatives]
        lines.append("    </Derivatives>")
    unknowns = sorted([k for k in outputs if k not in state_row.values()] + derivatives)
    lines.append("    <InitialUnknowns>")
    lines += [f'      <Unknown index="{k}"/>' for k in unknowns]
    lines.append("    </InitialUnknowns>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def export_fmu(
    system: System,
    out_dir: str | Path,
    *,
    name: str,
    fs: float,
    solver: RK4 | Sampled,
    t_end: float = 1.0,
    params: dict | None = None,
    x0: dict | None = None,
    channels=None,
) -> Path:
    """Write ``<out_dir>/<name>.fmu``: an FMI 2.0 Co-Simulation FMU of ``system`` (module docstring).

    Parameters
    ----------
    system : System
        A continuous system (no digital controllers or holds).
    out_dir : path
        Folder the FMU is written into (created).
    name : str
        Model identifier: letters, digits and ``_``.
    fs : float
        Communication rate, Hz: the FMU steps by ``1/fs`` (or whole multiples).
    solver : RK4 or Sampled
        The step: ``solver.steps_per_sample(fs)`` RK4 steps per communication step; for a system
        with digital control the sampled backend's settings (``fs`` must be its control rate).
    t_end : float
        The default experiment's stop time, s.
    params, x0 : dict, optional
        Parameter overrides (the FMU's start values) and start values of states.
    channels : list of str, optional
        Recorded outputs (patterns), as for :func:`~workbench.solvers.simulate`.

    Raises
    ------
    InputError
        For a solver that is not RK4 or Sampled(inner=RK4(...)), one that cannot run the system, a bad
        name or rate.
    WorkbenchError
        If the C compiler fails.
    """
    if not name.replace("_", "").isalnum() or not name[:1].isalpha():
        raise InputError("name", f"an FMU's model identifier must be letters, digits and _, got {name!r}")
    if not (np.isfinite(fs) and fs > 0):
        raise InputError("fs", f"expected a communication rate in Hz > 0, got {fs!r}")
    y_index = output_selection(system, channels)
    p = system.parameters(params)
    xs0 = system.start_state(x0, p) / system.x_scale
    inputs = list(system.u_names)
    u0 = np.asarray(system.u_default, dtype=float)
    x0_physical = None  # set for a continuous system: it is also a Model Exchange FMU
    if isinstance(solver, Sampled):
        solver.check_system(system)
        if not isinstance(solver.inner, RK4):
            raise InputError("solver", "an FMU steps with the compiled path: the sampled backend's inner RK4(...)")
        if abs(fs - solver.rate) > 1e-9 * solver.rate:
            raise InputError(
                "fs", f"an FMU with digital control steps one control period: fs must be {solver.rate:g} Hz"
            )
        lay = SampledLayout(system)
        dt = 1.0 / solver.rate
        fns = sampled_step_functions(system, solver, solver.inner.steps_per_sample(fs), y_index)
        xs0 = np.concatenate([xs0, u0[lay.iu_hold]])  # the holds start at their inputs' values, as in a run
        inputs = [system.u_names[i] for i in lay.iu_ext]
        u0 = u0[lay.iu_ext]
    elif isinstance(solver, RK4):
        solver.check_system(system)  # continuous only
        dt = 1.0 / float(fs)
        fns = step_functions(system, dt, solver.steps_per_sample(fs), y_index)
        x0_physical = xs0 * system.x_scale
    else:
        raise InputError(
            "solver",
            f"an FMU steps with the compiled path: expected RK4(...) or Sampled(inner=RK4(...)), got {solver!r}",
        )
    guid = hashlib.sha256(
        (
            "|".join([system.name, repr(dt), repr(solver), *system.p_names, *[system.y_names[j] for j in y_index]])
        ).encode()
    ).hexdigest()[:32]
    guid = f"{guid[:8]}-{guid[8:12]}-{guid[12:16]}-{guid[16:20]}-{guid[20:32]}"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu-") as tmp:
        root = Path(tmp) / "fmu"
        src = root / "sources"
        binaries = root / "binaries" / "linux64"
        src.mkdir(parents=True)
        binaries.mkdir(parents=True)
        gen = ca.CodeGenerator("wb_model.c", {"with_header": True})
        for fn in fns:
            gen.add(fn)
        gen.generate(str(src) + "/")
        defaults = [
            "/* generated by drivetrain-workbench: sizes and start values of this model */",
            f"#define WB_NX {len(xs0)}",
            f"#define WB_NP {len(p)}",
            f"#define WB_NU {len(inputs)}",
            f"#define WB_NY {len(y_index)}",
            f"#define WB_DT {dt!r}",
            f"#define WB_ME {0 if x0_physical is None else 1}",
            "static const double wb_xs[] = {"
            + ", ".join(repr(float(v)) for v in (system.x_scale if x0_physical is not None else []))
            + ("0" if x0_physical is None or not len(system.x_scale) else "")
            + "};",
            f'#define WB_GUID "{{{guid}}}"',
            "static const double wb_x0[] = {"
            + ", ".join(repr(float(v)) for v in xs0)
            + (", 0" if not len(xs0) else "")
            + "};",
            "static const double wb_p0[] = {"
            + ", ".join(repr(float(v)) for v in p)
            + (", 0" if not len(p) else "")
            + "};",
            "static const double wb_u0[] = {"
            + ", ".join(repr(float(v)) for v in u0)
            + ("0" if not len(u0) else "")
            + "};",
        ]
        (src / "wb_defaults.h").write_text("\n".join(defaults) + "\n")
        shutil.copy(WRAPPER, src / "fmu_wrapper.c")
        lib = binaries / f"{name}.so"
        cmd = [
            compiler(),
            "-shared",
            "-fPIC",
            "-O2",
            f"-DWB_MODEL_IDENTIFIER={name}",
            "-I",
            str(src),
            str(src / "wb_model.c"),
            str(src / "fmu_wrapper.c"),
            "-o",
            str(lib),
            "-lm",
        ]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode:
            raise WorkbenchError(f"compiling the FMU failed: {done.stderr.strip()[-2000:]}")
        (root / "modelDescription.xml").write_text(
            model_description(name, guid, system, p, inputs, y_index, dt, t_end, x0_physical)
        )
        path = out_dir / f"{name}.fmu"
        tmp_zip = out_dir / f".{name}.fmu.part"
        with zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(root.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(root).as_posix())
        tmp_zip.replace(path)
    return path
