"""Compile CasADi functions to C and call them on numpy arrays without copies.

:class:`CompiledFunction` generates C code for a :class:`casadi.Function`
(``Function.generate``), compiles it with the machine's C compiler into a
shared library (cached by a hash of the function and the flags), and calls it
through ``ctypes`` with pointers into numpy arrays. That avoids two costs of
calling CasADi from Python on large data: the virtual machine's evaluation
and the conversion of the result (a ``DM``) into numpy, which costs about
40 ns per number (measured: ``.full()`` on 100 MB takes 1.5 s).

Libraries live in a verified cache (:mod:`workbench.compile_cache`). Where
no C compiler is found, or compiling or loading fails, the same interface
evaluates the function with CasADi's virtual machine, after a one-line
:class:`CompilerWarning` (slower, same results); ``origin`` says which.

All inputs and outputs must be dense; numbers are passed in column-major
(Fortran) order, as CasADi stores them.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import subprocess
import tempfile
import threading
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from workbench.compile_cache import CompileCache, cache_key, compiler_identity, resolve_compiler
from workbench.errors import InputError, WorkbenchError

DEFAULT_FLAGS = ("-O3", "-ffast-math", "-fno-finite-math-only", "-fno-semantic-interposition")
"""Compiler flags: optimised; fast math but keeping NaN/inf semantics (clamps rely on comparisons);
no semantic interposition, so the generated helpers (``casadi_interpn``, ``casadi_low``, ``casadi_fmax``, ...),
which CasADi does not declare ``static``, can be inlined and specialised instead of being called through the
PLT (measured: the start-up's compiled period function about 20 % faster, tests/benchmarks,
docs/performance.md)."""

OPTIONAL_FLAGS = frozenset({"-fno-semantic-interposition"})
"""Flags dropped (once per compiler, tested on an empty file) where the compiler does not take them."""


INTERPN_1D = re.compile(
    r"casadi_interpn\(res\[0\], 1, (casadi_c\d+), (casadi_s\d+), (casadi_c\d+), arg\[0\], (casadi_s\d+), (\d+), iw, w\);"
)
"""A call of CasADi's generic n-D linear interpolation on a one-dimensional table (as CasADi generates it)."""

INTERPN_1D_BODY = """
static void casadi_interpn_1d(casadi_real* res, const casadi_real* grid, const casadi_int* offset,
    const casadi_real* values, const casadi_real* x, const casadi_int* lookup_mode, casadi_int m) {
  /* casadi_interpn for ndim = 1, the same operations in the same order: res = (0 + (1 - a) v_j) + a v_j+1 */
  casadi_int i, j, ng;
  casadi_real xi, a, c0, c1;
  const casadi_real *v0, *v1;
  xi = x ? x[0] : 0;
  ng = offset[1] - offset[0];
  grid += offset[0];
  j = casadi_low(xi, grid, ng, lookup_mode[0]);
  a = (xi - grid[j]) / (grid[j + 1] - grid[j]);
  c0 = 1 - a;
  c1 = a;
  v0 = values + j * m;
  v1 = v0 + m;
  for (i = 0; i < m; ++i) res[i] = (0 + c0 * v0[i]) + c1 * v1[i];
}
"""


LOW = "casadi_int casadi_low(casadi_real x,"
"""The start of the definition of CasADi's grid look-up (the interval of x on a grid)."""

LOW_INLINED = "#if defined(__GNUC__)\n__attribute__((always_inline))\n#endif\nstatic inline " + LOW
"""The same definition, inlined at every call (forced where the compiler speaks GNU C: gcc, clang): each call
site's grid and look-up mode are constants there, so the compiler drops the ``switch`` over the modes and
folds the uniform grid's start and step (measured: the start-up's compiled period function 7 % faster, every
recorded channel bit-identical, docs/performance.md)."""

SOURCE_STEPS = (
    "specialise_source v2 "
    + hashlib.sha256((INTERPN_1D.pattern + INTERPN_1D_BODY + LOW_INLINED).encode()).hexdigest()[:16]
)
"""What is done to the generated C before compiling (part of the cache key: a change of the pattern or the body
rebuilds by itself; bump the version when :func:`specialise_source` changes otherwise)."""


def specialise_source(source: str) -> str:
    """Generated C with CasADi's generic interpolation replaced where the table is one-dimensional,
    and its grid look-up ``casadi_low`` inlined where it is called (:data:`LOW_INLINED`).

    ``casadi_interpn`` serves any dimension and number of outputs: per call it clears the result,
    walks the 2^n corners with index arithmetic and flips a corner counter. For a 1-D table (the
    mesh-stiffness rows: 13 outputs over the phase, six calls per right-hand side of the start-up)
    that bookkeeping was most of its cost (13 % of the compiled time, docs/performance.md).
    ``casadi_interpn_1d`` does the same operations on the same numbers in the same order, so the
    results are unchanged (tests/workbench/test_codegen.py compares both against CasADi's
    virtual machine). Other calls, and sources without them, are returned unchanged.
    """
    if source.count(LOW) == 1:
        source = source.replace(LOW, LOW_INLINED)
    if not INTERPN_1D.search(source):
        return source
    start = source.find("void casadi_interpn(")
    end = source.find("\n}\n", start)
    if start < 0 or end < 0:
        return source
    end += len("\n}\n")
    source = source[:end] + INTERPN_1D_BODY + source[end:]
    return INTERPN_1D.sub(r"casadi_interpn_1d(res[0], \1, \2, \3, arg[0], \4, \5);", source)


class CompilerWarning(UserWarning):
    """No C compiler, or compiling or loading failed: functions run on CasADi's virtual machine instead."""


class CompileError(WorkbenchError):
    """The C compiler failed on generated code."""


ACCUMULATION_STEPS = "accumulated in C v2"
"""Tag of :func:`accumulation_source` in the cache key (bump it when the driver's text changes)."""


@dataclass(frozen=True)
class Accumulation:
    """``n`` steps of ``step`` whose first ``n_accum`` outputs are fed back into its first ``n_accum`` inputs,
    as CasADi's ``step.mapaccum(n, n_accum)`` does, but run by a loop in C that writes every step's other
    outputs straight into the result (:func:`accumulation_source`).

    ``sums`` lists per-step outputs whose values the loop also adds up as it writes them, while they are in
    the cache (:meth:`CompiledFunction.call_summed`): a NaN or an infinity anywhere makes a sum non-finite,
    so a finite sum proves a whole block finite without reading it again."""

    step: ca.Function
    n: int
    n_accum: int
    sums: tuple[int, ...] = ()


def accumulation_source(name: str, acc: Accumulation, f: ca.Function) -> str:
    """C of ``name``, a function with CasADi's calling convention and ``f``'s inputs and outputs, that runs
    ``acc.step`` ``acc.n`` times (its C generated beside it).

    ``f``'s layout: the first ``n_accum`` inputs are the start values and the first ``n_accum`` outputs
    the values after the last step; every other input is either one block for all steps (the step's size)
    or the steps' blocks side by side (n times its size), every other output the steps' blocks side by
    side. CasADi's nested ``mapaccum`` copies each step's outputs from level to level (a tenth of the
    start-up's compiled time, docs/performance.md); the loop writes them once, where they belong.
    With ``acc.sums``, a second entry point ``name_summed`` takes a pointer to one number per listed
    output in place of CasADi's unused memory index and returns there the sum of that output's values
    over all steps (:meth:`CompiledFunction.call_summed`).

    Raises
    ------
    WorkbenchError
        ``f`` does not have that layout, or its work vectors are smaller than the step's.
    """
    step, n, k = acc.step, acc.n, acc.n_accum
    bad = f.n_in() != step.n_in() or f.n_out() != step.n_out() or not 0 < k <= min(f.n_in(), f.n_out())
    bad = bad or f.sz_w() < step.sz_w() or f.sz_iw() < step.sz_iw()
    per_step_in = [f.nnz_in(i) == n * step.nnz_in(i) != step.nnz_in(i) for i in range(f.n_in())]
    for i in range(f.n_in()):
        bad = bad or (f.nnz_in(i) != step.nnz_in(i) and not per_step_in[i]) or (i < k and per_step_in[i])
    for i in range(f.n_out()):
        bad = bad or f.nnz_out(i) != (step.nnz_out(i) if i < k else n * step.nnz_out(i))
    if bad:
        raise WorkbenchError(f"{name}: not {n} accumulated steps of {step.name()} with {k} fed-back values")
    if any(not k <= o < f.n_out() for o in acc.sums) or len(set(acc.sums)) != len(acc.sums):
        raise WorkbenchError(
            f"{name}: sums {list(acc.sums)} must name distinct per-step outputs, each in {k}..{f.n_out() - 1} "
            f"(outputs 0..{k - 1} are the fed-back values)"
        )
    offsets = np.concatenate([[0], np.cumsum([step.nnz_out(i) for i in range(k)])]).astype(int)
    lines = [
        "",
        f"/* {name}: {n} steps of {step.name()}, its first {k} outputs fed back (workbench.codegen);"
        + (f" with sums: the values of outputs {', '.join(map(str, acc.sums))} added into sums[]" if acc.sums else "")
        + " */",
        f"static int {name}_steps(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, "
        "casadi_real* sums) {",
        f"  const casadi_real* a[{max(step.sz_arg(), 1)}];",
        f"  casadi_real* r[{max(step.sz_res(), 1)}];",
        f"  casadi_real acc[2][{max(int(offsets[-1]), 1)}];",
        "  casadi_int i, j;",
    ]
    if acc.sums:
        lines.append(f"  if (sums) for (j = 0; j < {len(acc.sums)}; ++j) sums[j] = 0;")
    lines += [
        f"  for (i = 0; i < {n}; ++i) {{",
        "    casadi_real* now = acc[i & 1];",
        "    casadi_real* next = acc[(i + 1) & 1];",
    ]
    for i in range(f.n_in()):
        if i < k:
            lines.append(f"    a[{i}] = i ? now + {offsets[i]} : arg[{i}];")
        elif per_step_in[i]:
            lines.append(f"    a[{i}] = arg[{i}] ? arg[{i}] + i * {step.nnz_in(i)} : 0;")
        else:
            lines.append(f"    a[{i}] = arg[{i}];")
    for i in range(f.n_out()):
        if i < k:
            lines.append(f"    r[{i}] = next + {offsets[i]};")
        else:
            lines.append(f"    r[{i}] = res[{i}] ? res[{i}] + i * {step.nnz_out(i)} : 0;")
    lines.append(f"    if ({step.name()}(a, r, iw, w, 0)) return 1;")
    for j, o in enumerate(acc.sums):  # the step's block is in the cache now
        lines += [
            f"    if (sums && r[{o}]) {{",
            "      casadi_real s = 0;",
            f"      for (j = 0; j < {step.nnz_out(o)}; ++j) s += r[{o}][j];",
            f"      sums[{j}] += s;",
            "    }",
        ]
    lines.append("  }")
    for i in range(k):
        lines.append(
            f"  if (res[{i}]) for (j = 0; j < {step.nnz_out(i)}; ++j) res[{i}][j] = acc[{n} & 1][{offsets[i]} + j];"
        )
    lines += [
        "  return 0;",
        "}",
        "",
        f"CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
        "casadi_real* w, int mem) {",
        f"  return {name}_steps(arg, res, iw, w, 0);",
        "}",
        "",
    ]
    if acc.sums:
        lines += [
            f"CASADI_SYMBOL_EXPORT int {name}_summed(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
            "casadi_real* w, casadi_real* sums) {",
            f"  return {name}_steps(arg, res, iw, w, sums);",
            "}",
            "",
        ]
    return "\n".join(lines)


class CallMemory:
    """What one call of a compiled CasADi function writes besides its outputs: the argument and result
    pointer arrays and the integer and real work vectors (sizes from ``f.sz_arg()``, ``sz_res``, ``sz_iw``,
    ``sz_w``). One per thread that calls the function."""

    def __init__(self, f: ca.Function):
        self.arg = (ctypes.c_void_p * max(f.sz_arg(), 1))()
        self.res = (ctypes.c_void_p * max(f.sz_res(), 1))()
        self._iw = np.zeros(max(f.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(f.sz_w(), 1), dtype=np.float64)
        self.iw = self._iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))
        self.w = self._w.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class CompiledFunction:
    """A CasADi function compiled to C, called on numpy arrays.

    Parameters
    ----------
    f : casadi.Function
        Dense inputs and outputs.
    flags : tuple of str
        C compiler flags.
    compile : bool
        False forces the CasADi virtual machine (the reference the compiled
        path is tested against).

    Calling ``cf(*args, out=None)`` returns the outputs as numpy arrays of the
    function's output shapes; ``out`` may give preallocated arrays (any shape
    with the right number of elements, C- or F-contiguous as the layout
    requires: column-major order of the CasADi matrix) that are written in
    place. Several threads may call one compiled function at once: each has
    its own :class:`CallMemory` (the compiled code runs without the GIL).
    """

    def __init__(
        self,
        f: ca.Function,
        *,
        flags: tuple[str, ...] = DEFAULT_FLAGS,
        compile: bool = True,
        accumulate: Accumulation | None = None,
    ):
        self.f = f
        self.accumulate = accumulate
        """Where given, the compiled code is this loop (:func:`accumulation_source`) and ``f`` (the same
        steps by CasADi's ``mapaccum``) runs on the virtual machine only."""
        self.name = f.name()
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise InputError(f"{self.name}.{f.name_in(i)}", "input must be dense to be compiled")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise InputError(f"{self.name}.{f.name_out(i)}", "output must be dense to be compiled")
        self.n_in = [f.nnz_in(i) for i in range(f.n_in())]
        self.shape_in = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
        self.shape_out = [(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())]
        self.compiled = False
        self.origin = "virtual machine"
        """``"built"``, ``"loaded"`` (from the cache), ``"rebuilt"`` (a cache entry failed its check) or
        ``"virtual machine"``."""
        if not compile:
            return
        compiler = resolve_compiler()
        if compiler is None:
            self._fall_back("no C compiler found")
            return
        try:
            self._compile_and_load(compiler, flags)
        except (CompileError, OSError) as err:
            self._fall_back(str(err).splitlines()[0])

    def _fall_back(self, why: str) -> None:
        warnings.warn(
            f"{self.name}: {why}; running CasADi's virtual machine instead (slower, same results)",
            CompilerWarning,
            stacklevel=3,
        )

    # ------------------------------------------------------------------ build
    def _compile_and_load(self, compiler: str, flags) -> None:
        flags = usable_flags(compiler, tuple(flags))
        cache = CompileCache()
        build_flags = " ".join(flags) + " | link -shared -lm | " + SOURCE_STEPS
        source = ""
        if self.accumulate is not None:
            source = accumulation_source(self.name, self.accumulate, self.f)  # checks the layout first
            build_flags += f" | {ACCUMULATION_STEPS} {hashlib.sha256(source.encode()).hexdigest()[:16]}"
        key = cache_key(self.f.serialize(), build_flags, ca.CasadiMeta.version(), compiler_identity(compiler))
        stem = f"{self.name}_{key}"

        def build(tmp_so: Path, work: Path) -> None:
            c_file = work / f"{self.name}.c"
            cwd = os.getcwd()
            try:
                os.chdir(work)
                (self.f if self.accumulate is None else self.accumulate.step).generate(
                    c_file.name, {"with_header": False}
                )
            finally:
                os.chdir(cwd)
            c_file.write_text(specialise_source(c_file.read_text()) + source)
            # Compile and link in two steps: linking with -ffast-math would add gcc's
            # crtfastmath.o, whose constructor sets flush-to-zero for the whole process
            # (subnormal numbers in numpy would become 0 once the library is loaded).
            o_file = work / f"{self.name}.o"
            for cmd, product in (
                ([compiler, "-c", "-fPIC", *flags, "-o", str(o_file), str(c_file)], o_file),
                ([compiler, "-shared", "-o", str(tmp_so), str(o_file), "-lm"], tmp_so),
            ):
                proc = subprocess.run(cmd, capture_output=True, text=True)
                if proc.returncode != 0 or not product.is_file():
                    raise CompileError(f"compiling {self.name} failed ({' '.join(cmd)}): {proc.stderr[-2000:]}")

        so = cache.library(stem, build)
        try:
            self._load(so)
        except OSError:  # verified but not loadable (e.g. built for another libc): rebuild once
            cache.discard(stem)
            so = cache.library(stem, build)
            self._load(so)
        self.origin = cache.last_origin
        self.compiled = True

    def _load(self, so: Path) -> None:
        self._lib = ctypes.CDLL(str(so))
        fn = getattr(self._lib, self.name)
        fn.restype = ctypes.c_int
        fn.argtypes = [
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_longlong),
            ctypes.POINTER(ctypes.c_double),
            ctypes.c_int,
        ]
        self._fn = fn
        self._fn_summed = None
        if self.accumulate is not None and self.accumulate.sums:
            fs = getattr(self._lib, f"{self.name}_summed")
            fs.restype = ctypes.c_int
            fs.argtypes = [*fn.argtypes[:4], ctypes.POINTER(ctypes.c_double)]
            self._fn_summed = fs
        self._memory = threading.local()

    def _thread_memory(self) -> CallMemory:
        """This thread's argument and result pointers and work vectors: the compiled code runs without the
        GIL (ctypes releases it), so two threads calling one function must not share them."""
        mem = getattr(self._memory, "m", None)
        if mem is None:
            mem = self._memory.m = CallMemory(self.f)
        return mem

    # ------------------------------------------------------------------ call
    def call_summed(self, *args, out: list[np.ndarray], sums: np.ndarray) -> None:
        """As ``cf(*args, out=out)``, and ``sums[j]`` = the sum of the values of output ``accumulate.sums[j]``
        (added up in C as the loop writes them; on the virtual machine by numpy): a finite sum proves that
        output free of NaN and infinities; a non-finite one says only to look closer (finite values can
        overflow their sum).

        Raises
        ------
        InputError
            The function sums no outputs, or ``sums`` is not a float64 array of one number per summed output.
        """
        listed = () if self.accumulate is None else self.accumulate.sums
        if not listed:
            raise InputError(self.name, "sums no outputs (Accumulation.sums)")
        if sums.dtype != np.float64 or sums.shape != (len(listed),) or not sums.flags.c_contiguous:
            raise InputError(f"{self.name}.sums", f"expected a contiguous float64 array of {len(listed)} numbers")
        flat = self._inputs(args)
        self._check_out(out)
        if not self.compiled or self._fn_summed is None:
            self(*flat, out=out)
            with np.errstate(invalid="ignore", over="ignore"):
                sums[:] = [np.sum(out[o]) for o in listed]
            return
        self._call_compiled(self._fn_summed, flat, out, sums.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))

    def _inputs(self, args) -> list[np.ndarray]:
        """The inputs as contiguous float64 vectors in column-major order, their sizes checked."""
        if len(args) != len(self.n_in):
            raise InputError(self.name, f"expected {len(self.n_in)} inputs, got {len(args)}")
        flat = []
        for i, (a, n) in enumerate(zip(args, self.n_in)):
            v = np.asarray(a, dtype=np.float64)
            v = v.reshape(-1, order="F") if v.ndim > 1 else v.reshape(-1)
            if v.size != n:
                raise InputError(f"{self.name}.{self.f.name_in(i)}", f"expected {n} numbers, got {v.size}")
            flat.append(np.ascontiguousarray(v))
        return flat

    def _check_out(self, out) -> None:
        for i, (o, (r, c)) in enumerate(zip(out, self.shape_out)):
            if o.size != r * c or o.dtype != np.float64 or not (o.flags.c_contiguous or o.flags.f_contiguous):
                raise InputError(
                    f"{self.name}.{self.f.name_out(i)}",
                    f"output buffer must be contiguous float64 with {r * c} numbers",
                )

    def _call_compiled(self, fn, flat: list[np.ndarray], out: list[np.ndarray], last) -> None:
        """The compiled entry point ``fn`` on the checked inputs ``flat`` (:meth:`_inputs`) into the checked
        buffers ``out``; ``last`` its fifth argument (CasADi's memory index, or the sums' pointer)."""
        mem = self._thread_memory()
        for i, v in enumerate(flat):
            mem.arg[i] = v.ctypes.data
        for i, o in enumerate(out):
            mem.res[i] = o.ctypes.data
        flag = fn(mem.arg, mem.res, mem.iw, mem.w, last)
        if flag != 0:
            raise WorkbenchError(f"compiled {self.name} returned error flag {flag}")

    def __call__(self, *args, out=None) -> list[np.ndarray]:
        flat = self._inputs(args)
        if out is None:
            out = [np.empty(r * c, dtype=np.float64) for r, c in self.shape_out]
            shaped = True
        else:
            shaped = False
            self._check_out(out)
        if not self.compiled:
            res = self.f(*[v.reshape(shape, order="F") for v, shape in zip(flat, self.shape_in)])
            values = [res] if self.f.n_out() == 1 else list(res)
            for o, value in zip(out, values):
                o.reshape(-1, order="A")[:] = np.asarray(value).reshape(
                    -1, order="F"
                )  # memory order = column-major data
        else:
            self._call_compiled(self._fn, flat, out, 0)
        if shaped:
            return [o.reshape((r, c), order="F") for o, (r, c) in zip(out, self.shape_out)]
        return out


def usable_flags(compiler: str, flags: tuple[str, ...]) -> tuple[str, ...]:
    """``flags`` without the :data:`OPTIONAL_FLAGS` that ``compiler`` rejects (the others are kept as given)."""
    return tuple(f for f in flags if f not in OPTIONAL_FLAGS or _accepts(compiler, f))


@cache
def _accepts(compiler: str, flag: str) -> bool:
    """True if ``compiler`` compiles an empty C file with ``flag`` (warnings count as rejection)."""
    with tempfile.TemporaryDirectory(prefix="workbench-flag-") as work:
        src = Path(work) / "probe.c"
        src.write_text("int workbench_probe(void) { return 0; }\n")
        try:
            proc = subprocess.run(
                [compiler, "-c", "-fPIC", "-Werror", flag, "-o", str(Path(work) / "probe.o"), str(src)],
                capture_output=True,
                text=True,
                timeout=60,
            )
        except (OSError, subprocess.SubprocessError):
            return False
        return proc.returncode == 0
