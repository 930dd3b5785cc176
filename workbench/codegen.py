"""Compile CasADi functions to C and call them on numpy arrays without copies.

:class:`CompiledFunction` generates C code for a :class:`casadi.Function`
(``Function.generate``), compiles it with the machine's C compiler into a
shared library (cached by a hash of the function and the flags), and calls it
through ``ctypes`` with pointers into numpy arrays. That avoids two costs of
calling CasADi from Python on large data: the virtual machine's evaluation
and the conversion of the result (a ``DM``) into numpy, which costs about
40 ns per number (measured: ``.full()`` on 100 MB takes 1.5 s).

Where no C compiler is found, the same interface evaluates the function with
CasADi's virtual machine, after a one-line warning (slower, same results).

All inputs and outputs must be dense; numbers are passed in column-major
(Fortran) order, as CasADi stores them.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from workbench.errors import InputError, WorkbenchError

DEFAULT_FLAGS = ("-O3", "-ffast-math", "-fno-finite-math-only")
"""Compiler flags: optimised; fast math but keeping NaN/inf semantics (clamps rely on comparisons)."""


class CompilerWarning(UserWarning):
    """No C compiler: functions run on CasADi's virtual machine instead."""


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc`` or ``gcc`` on the PATH, else None."""
    cc = os.environ.get("CC")
    if cc and shutil.which(cc):
        return cc
    return shutil.which("cc") or shutil.which("gcc")


def cache_dir() -> Path:
    """Folder of compiled libraries (``$WORKBENCH_CACHE`` or ``~/.cache/drivetrain-workbench``)."""
    root = os.environ.get("WORKBENCH_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "drivetrain-workbench")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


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
    place.
    """

    def __init__(self, f: ca.Function, *, flags: tuple[str, ...] = DEFAULT_FLAGS, compile: bool = True):
        self.f = f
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
        compiler = find_compiler() if compile else None
        if compile and compiler is None:
            warnings.warn(
                "no C compiler found: running CasADi's virtual machine instead (slower, same results)",
                CompilerWarning,
                stacklevel=2,
            )
        if compiler is not None:
            self._load(self._build(compiler, flags))
            self.compiled = True

    # ------------------------------------------------------------------ build
    def _build(self, compiler: str, flags) -> Path:
        blob = self.f.serialize() + "|" + " ".join(flags) + "|" + ca.CasadiMeta.version()
        key = hashlib.sha1(blob.encode()).hexdigest()[:16]
        so = cache_dir() / f"{self.name}_{key}.so"
        if so.exists():
            return so
        with tempfile.TemporaryDirectory() as tmp:
            c_file = Path(tmp) / f"{self.name}.c"
            cwd = os.getcwd()
            try:
                os.chdir(tmp)
                self.f.generate(c_file.name, {"with_header": False})
            finally:
                os.chdir(cwd)
            tmp_so = Path(tmp) / so.name
            cmd = [compiler, "-shared", "-fPIC", *flags, "-o", str(tmp_so), str(c_file), "-lm"]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise WorkbenchError(f"compiling {self.name} failed ({' '.join(cmd)}):\n{proc.stderr[-2000:]}")
            shutil.move(str(tmp_so), so)
        return so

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
        f = self.f
        self._arg = (ctypes.c_void_p * max(f.sz_arg(), 1))()
        self._res = (ctypes.c_void_p * max(f.sz_res(), 1))()
        self._iw = np.zeros(max(f.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(f.sz_w(), 1), dtype=np.float64)

    # ------------------------------------------------------------------ call
    def __call__(self, *args, out=None) -> list[np.ndarray]:
        if len(args) != len(self.n_in):
            raise InputError(self.name, f"expected {len(self.n_in)} inputs, got {len(args)}")
        flat = []
        for i, (a, n) in enumerate(zip(args, self.n_in)):
            v = np.asarray(a, dtype=np.float64)
            v = v.reshape(-1, order="F") if v.ndim > 1 else v.reshape(-1)
            if v.size != n:
                raise InputError(f"{self.name}.{self.f.name_in(i)}", f"expected {n} numbers, got {v.size}")
            flat.append(np.ascontiguousarray(v))
        if out is None:
            out = [np.empty(r * c, dtype=np.float64) for r, c in self.shape_out]
            shaped = True
        else:
            shaped = False
            for i, (o, (r, c)) in enumerate(zip(out, self.shape_out)):
                if o.size != r * c or o.dtype != np.float64 or not (o.flags.c_contiguous or o.flags.f_contiguous):
                    raise InputError(
                        f"{self.name}.{self.f.name_out(i)}",
                        f"output buffer must be contiguous float64 with {r * c} numbers",
                    )
        if not self.compiled:
            res = self.f(*[v.reshape(shape, order="F") for v, shape in zip(flat, self.shape_in)])
            values = [res] if self.f.n_out() == 1 else list(res)
            for o, value in zip(out, values):
                o.reshape(-1, order="A")[:] = np.asarray(value).reshape(
                    -1, order="F"
                )  # memory order = column-major data
        else:
            for i, v in enumerate(flat):
                self._arg[i] = v.ctypes.data
            for i, o in enumerate(out):
                self._res[i] = o.ctypes.data
            flag = self._fn(
                self._arg,
                self._res,
                self._iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
                self._w.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                0,
            )
            if flag != 0:
                raise WorkbenchError(f"compiled {self.name} returned error flag {flag}")
        if shaped:
            return [o.reshape((r, c), order="F") for o, (r, c) in zip(out, self.shape_out)]
        return out
