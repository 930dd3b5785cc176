"""The compiled-code cache: a damaged, planted or shared entry is never loaded; concurrent first runs are safe."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from workbench import InputError
from workbench.codegen import CompiledFunction, CompilerWarning
from workbench.compile_cache import CacheWarning

ROOT = Path(__file__).resolve().parents[2]


def square_sum(name="square_sum"):
    x = ca.MX.sym("x", 3)
    return ca.Function(name, [x], [ca.sumsqr(x) + 1.0])


def value(cf):
    return float(cf(np.array([1.0, 2.0, 3.0]))[0][0, 0])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("WORKBENCH_CACHE", str(folder))
    return folder


def library(folder):
    (so,) = folder.glob("*.so")
    return so


def test_built_once_then_loaded_from_the_cache(cache):
    first, second = CompiledFunction(square_sum()), CompiledFunction(square_sum())
    assert (first.origin, second.origin) == ("built", "loaded")
    assert value(first) == value(second) == 15.0
    assert oct(cache.stat().st_mode & 0o777) == "0o700"
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]  # no temporary left behind


@pytest.mark.parametrize("damage", ["truncate", "corrupt", "replace"])
def test_a_damaged_library_is_rebuilt_not_loaded(cache, damage):
    CompiledFunction(square_sum())
    so = library(cache)
    data = bytearray(so.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 3]
    elif damage == "corrupt":  # same size, a few bytes changed (as an edited constant would be)
        mid = len(data) // 2
        data[mid : mid + 8] = bytes(b ^ 0xFF for b in data[mid : mid + 8])  # every bit of 8 bytes flipped
    else:
        data = bytearray(os.urandom(len(data)))
    # damaged as by another process (a new file in its place: this process keeps the library it has mapped)
    damaged = so.with_name("damaged.tmp")
    damaged.write_bytes(bytes(data))
    os.replace(damaged, so)
    again = CompiledFunction(square_sum())
    assert again.origin == "rebuilt" and value(again) == 15.0


def test_a_folder_others_may_write_is_not_used(cache):
    cache.mkdir(mode=0o700)
    os.chmod(cache, 0o777)
    with pytest.warns(CacheWarning, match="may be written by others"):
        cf = CompiledFunction(square_sum("planted_case"))
    assert value(cf) == 15.0 and not list(cache.glob("*.so"))  # nothing written to, or loaded from, it


def test_a_folder_of_another_user_is_not_used(cache):
    if os.getuid() != 0:
        pytest.skip("needs root to give the folder to another user")
    cache.mkdir(mode=0o700)
    os.chown(cache, 65534, 65534)
    with pytest.warns(CacheWarning, match="belongs to another user"):
        cf = CompiledFunction(square_sum("other_user_case"))
    assert value(cf) == 15.0


def test_a_read_only_folder_falls_back_with_a_warning(cache):
    cache.mkdir(mode=0o700)
    if os.getuid() == 0:  # root writes through permission bits: make the folder a read-only mount instead
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,mode=0700", "tmpfs", str(cache)]).returncode:
            pytest.skip("root writes into any folder and no read-only tmpfs can be mounted here")
        undo = ["umount", str(cache)]
    else:
        os.chmod(cache, 0o500)
        undo = ["chmod", "700", str(cache)]
    try:
        with pytest.warns(CacheWarning, match="not writable"):
            assert value(CompiledFunction(square_sum("read_only_case"))) == 15.0
    finally:
        subprocess.run(undo)


def test_a_compiler_named_by_cc_must_exist(cache, monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(InputError) as e:
        CompiledFunction(square_sum())
    assert e.value.field == "CC"


def test_a_failing_compiler_falls_back_to_the_virtual_machine(cache, monkeypatch):
    monkeypatch.setenv("CC", "false")  # exists, always fails
    with pytest.warns(CompilerWarning, match="compiling square_sum failed"):
        cf = CompiledFunction(square_sum())
    assert cf.origin == "virtual machine" and not cf.compiled and value(cf) == 15.0


def test_concurrent_first_runs_with_the_temp_folder_on_another_filesystem(tmp_path):
    """Two processes compile the same function at once, TMPDIR on a tmpfs and the cache on disk: one builds,
    the other waits and loads; both compute the right value."""
    shm = Path("/dev/shm")
    if not shm.is_dir():
        pytest.skip("no tmpfs at /dev/shm")
    script = textwrap.dedent(
        """
        import sys, casadi as ca, numpy as np
        from workbench.codegen import CompiledFunction
        x = ca.MX.sym("x", 200)
        expr = sum(ca.sin(x[i]) * x[(i + 1) % 200] for i in range(200))  # some seconds of compiling
        cf = CompiledFunction(ca.Function("concurrent_case", [x], [expr]))
        v = float(cf(np.linspace(0, 1, 200))[0][0, 0])
        print(cf.origin, repr(v))
        """
    )
    env = os.environ | {"WORKBENCH_CACHE": str(tmp_path / "cache"), "TMPDIR": str(shm), "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1].decode()[-500:] for o in outs]
    lines = sorted(o[0].decode().split() for o in outs)
    assert [line[0] for line in lines] == ["built", "loaded"]
    assert lines[0][1] == lines[1][1]


def test_a_cache_path_that_cannot_be_created_falls_back_with_a_warning(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("WORKBENCH_CACHE", str(blocker / "cache"))
    with pytest.warns(CacheWarning, match="cannot be created"):
        assert value(CompiledFunction(square_sum("uncreatable_case"))) == 15.0


def test_loading_a_library_leaves_the_processor_floating_point_state_alone(tmp_path):
    # gcc links crtfastmath.o into a library linked with -ffast-math; its constructor turns on
    # flush-to-zero for the whole process, so numpy's subnormal numbers would become 0.
    script = textwrap.dedent(
        """
        import casadi as ca, numpy as np
        from workbench.codegen import CompiledFunction
        x = ca.SX.sym("x")
        cf = CompiledFunction(ca.Function("ftz_probe", [x], [2 * x]))
        assert cf.origin == "built", cf.origin
        print(np.float64(2.2250738585072014e-308) / 4)
        """
    )
    env = {**os.environ, "WORKBENCH_CACHE": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) == pytest.approx(2.2250738585072014e-308 / 4, rel=1e-12)


def test_optional_flags_the_compiler_rejects_are_dropped(monkeypatch):
    import workbench.codegen as codegen
    from workbench.compile_cache import resolve_compiler

    cc = resolve_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    bogus = "-fworkbench-no-such-flag"
    monkeypatch.setattr(codegen, "OPTIONAL_FLAGS", codegen.OPTIONAL_FLAGS | {bogus})
    assert codegen.usable_flags(cc, ("-O2", bogus)) == ("-O2",)
    assert codegen.usable_flags(cc, ("-O2", "-fno-such-mandatory-flag")) == ("-O2", "-fno-such-mandatory-flag")
