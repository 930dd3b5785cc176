"""Streamed results: the anti-alias decimation, runs written to HDF5 as they go, lazy reading, bounded memory."""

import tracemalloc
from pathlib import Path

import h5py
import numpy as np
import pytest
from builders import two_inertia_shaft

from workbench import InputError, Results, SolverError, simulate
from workbench.decimation import ATTENUATION_DB, Decimator, anti_alias_taps
from workbench.result_file import STREAM_FORMAT
from workbench.solvers import RK4, Recording


def one_shot_decimation(x: np.ndarray, q: int) -> np.ndarray:
    """Independent reference: full convolution of the edge-padded signal, centred, every q-th sample."""
    h = anti_alias_taps(q)
    M = (len(h) - 1) // 2
    padded = np.concatenate([np.full(M, x[0]), x, np.full(M, x[-1])])
    y = np.convolve(padded, h, mode="valid")  # y[i] is centred on x[i]
    return y[::q]


@pytest.mark.parametrize("q", [2, 5, 16])
def test_streaming_decimation_equals_the_one_shot_filter_for_any_blocks(q):
    rng = np.random.default_rng(q)
    x = rng.standard_normal(5000)
    dec = Decimator(q, 1)
    out, k = [], 0
    for m in rng.integers(1, 700, size=100):
        out.append(dec.push(x[k : k + m, None]))
        k += m
        if k >= len(x):
            break
    out.append(dec.push(x[k:, None]))
    out.append(dec.finish())
    y = np.concatenate(out)[:, 0]
    ref = one_shot_decimation(x, q)
    assert len(y) == Decimator.stored_length(len(x), q) == len(ref)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)


def test_decimation_passes_the_pass_band_without_delay_and_stops_what_would_alias():
    fs, q = 16000.0, 16  # to 1 kHz: new Nyquist 500 Hz
    t = np.arange(160000) / fs
    inside = np.sin(2 * np.pi * 300.0 * t + 0.3)  # 0.6 of the new Nyquist frequency: pass band
    alias = np.sin(2 * np.pi * 1650.0 * t)  # would fold onto 350 Hz
    dec = Decimator(q, 2)
    y = np.concatenate([dec.push(np.column_stack([inside, alias])[i : i + 3000]) for i in range(0, len(t), 3000)])
    y = np.concatenate([y, dec.finish()])
    mid = slice(200, -200)  # away from the held ends
    np.testing.assert_allclose(y[mid, 0], inside[::q][mid], atol=1e-3)  # amplitude and phase: no delay
    assert np.max(np.abs(y[mid, 1])) < 10 ** (-ATTENUATION_DB / 20) * 1.5


def two_inertia(k=1e4):
    """The shared two-inertia drivetrain (tests/builders.py)."""
    return two_inertia_shaft(k)


TORQUE = {"motor.torque_ref": lambda t: np.sin(40.0 * t) + (t > 0.1)}


def test_a_streamed_run_is_the_in_memory_run_and_is_read_lazily(tmp_path):
    sys_ = two_inertia()
    opts = RK4(max_step=1e-4, chunk=333)
    mem = simulate(sys_, 1.0, 2000.0, solver=opts, inputs=TORQUE)
    path = tmp_path / "run.h5"
    res = simulate(sys_, 1.0, 2000.0, solver=opts, inputs=TORQUE, recording=Recording(path, group="a", chunk=100))
    assert res.files is not None and len(res.files._cache) == 0  # nothing read yet
    with h5py.File(path) as f:
        assert f["a"].attrs["format"] == STREAM_FORMAT
    np.testing.assert_array_equal(res.t, mem.t)
    assert res.channels == mem.channels
    for c in mem.channels:
        np.testing.assert_array_equal(res[c], mem[c])  # float64: the same numbers
        assert res.units[c] == mem.units[c]
    assert res.meta["stats"]["output_samples"] == len(mem.t)
    # a slice reads only its part; a window stays lazy
    t, v = res.slice("l.speed", 0.25, 0.5)
    np.testing.assert_array_equal(v, mem["l.speed"][(mem.t >= 0.25) & (mem.t <= 0.5)])
    w = res.window(0.25, 0.5)
    np.testing.assert_array_equal(w.t, mem.window(0.25, 0.5).t)
    np.testing.assert_array_equal(w["m.speed"], mem.window(0.25, 0.5)["m.speed"])
    # values at a time read the samples around it only, and interpolate as the whole channel does
    for t in [0.0, 1e-4, 0.0005, 0.123456, 0.5, 0.9995, 1.0]:
        assert Results.load(path, "a").at("m.speed", t) == mem.at("m.speed", t)
    with pytest.raises(InputError, match="outside"):
        Results.load(path, "a").at("m.speed", 1.01)
    # saved elsewhere (a copy in blocks) and loaded again
    again = Results.load(res.save(tmp_path / "copy.h5", group="b"), "b")
    np.testing.assert_array_equal(again["shaft.twist"], mem["shaft.twist"])


def test_rates_and_float32_storage(tmp_path):
    sys_ = two_inertia()
    opts = RK4(max_step=1e-4)
    mem = simulate(sys_, 2.0, 8000.0, solver=opts, inputs=TORQUE)
    rec = Recording(tmp_path / "r.h5", rates={"*": 1000.0, "l.speed": 8000.0}, dtype="float32")
    res = simulate(sys_, 2.0, 8000.0, solver=opts, inputs=TORQUE, recording=rec)
    np.testing.assert_array_equal(res.time("l.speed"), mem.t)  # the last pattern wins
    np.testing.assert_allclose(res["l.speed"], mem["l.speed"], rtol=2**-23, atol=1e-30)
    np.testing.assert_array_equal(res.time("m.speed"), mem.t[::8])
    np.testing.assert_allclose(res["m.speed"], one_shot_decimation(mem["m.speed"], 8), rtol=1e-6, atol=1e-7)
    assert res.at("m.speed", 1.0) == pytest.approx(np.interp(1.0, mem.t[::8], res["m.speed"]))
    with pytest.raises(InputError, match="stored at 1000 Hz"):
        res.to_csv(tmp_path / "mixed.csv")


def test_recording_settings_are_checked_before_the_run(tmp_path):
    sys_ = two_inertia()
    with pytest.raises(InputError, match="matches no recorded channel"):
        simulate(sys_, 0.1, 1000.0, solver="rk4", recording=Recording(tmp_path / "x.h5", rates={"nothing.*": 100.0}))
    with pytest.raises(InputError, match="whole number"):
        simulate(sys_, 0.1, 1000.0, solver="rk4", recording=Recording(tmp_path / "x.h5", rates={"*": 300.0}))
    with pytest.raises(InputError, match="dtype"):
        Recording(tmp_path / "x.h5", dtype="float16")
    with pytest.raises(InputError, match="rates"):
        Recording(tmp_path / "x.h5", rates={"*": -1.0})
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError, match="threads"):
            Recording(tmp_path / "x.h5", threads=bad)


def test_background_and_inline_compression_store_the_same_numbers(tmp_path):
    """threads=0 (each chunk compressed on the writing thread, as a sweep's workers record) and the default
    background threads, for a run with decimated channels and a partial last chunk."""
    sys_ = two_inertia()
    runs = {}
    for threads in (0, None):
        rec = Recording(tmp_path / f"{threads}.h5", rates={"m.*": 1000.0}, chunk=1000, threads=threads)
        res = simulate(sys_, 2.0, 8000.0, solver=RK4(max_step=1e-4), inputs=TORQUE, recording=rec)
        runs[threads] = {c: res[c] for c in res.channels}
    assert runs[0].keys() == runs[None].keys()
    for c in runs[0]:
        np.testing.assert_array_equal(runs[0][c], runs[None][c])


def test_a_failed_streamed_run_keeps_the_samples_before_the_failure(tmp_path):
    sys_ = two_inertia(k=1e9)  # RK4 at this step is unstable for the shaft mode: the run diverges
    rec = Recording(tmp_path / "f.h5", group="case")
    with pytest.raises(SolverError) as err:
        simulate(sys_, 1.0, 1000.0, solver=RK4(chunk=50), inputs=TORQUE, recording=rec)
    part = err.value.partial
    assert part.files is not None and 1 < len(part.t) < 1001
    assert np.all(np.isfinite(part["m.speed"]))
    assert part.t[-1] == pytest.approx(err.value.t_reached)
    assert "failed" in Results.load(tmp_path / "f.h5", "case").meta


def test_memory_of_a_streamed_run_does_not_grow_with_its_length(tmp_path):
    sys_ = two_inertia()
    n = 400_000  # 9 channels x 400k samples: 29 MB if held
    opts = RK4(max_step=1e-4, chunk=4000)
    simulate(sys_, 0.01, 10000.0, solver=opts, recording=Recording(tmp_path / "w.h5"))  # build outside
    tracemalloc.start()
    res = simulate(sys_, n / 10000.0, 10000.0, solver=opts, recording=Recording(tmp_path / "m.h5", chunk=4096))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    held = 8 * n * len(res.channels)
    assert peak < 0.15 * held, (peak, held)
    assert len(res["l.speed"]) == n + 1


EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "two-inertia.toml"


def test_the_command_line_streams_with_the_storage_flags(tmp_path, capsys):
    from workbench.cli import main

    out = tmp_path / "o"
    flags = ["--store-rate", "*=1000", "--store-rate", "*.speed=10000", "--float32", "--compression", "lzf"]
    assert main(["run", str(EXAMPLE), "--out", str(out), "--quiet", *flags]) == 0
    res = Results.load(out / "results.h5")
    assert res.files is not None and res.files.dtypes_of(res.channels[0]) == np.float32
    speeds = [c for c in res.channels if c.endswith(".speed")]
    assert speeds and all(len(res.time(c)) == 10001 for c in speeds)
    others = [c for c in res.channels if c not in speeds]
    assert others and all(len(res.time(c)) == 1001 for c in others)
    assert not list(out.glob(".scratch-*")) and not list(out.glob(".staging-*"))
    capsys.readouterr()
    for bad, flag in ((["--store-rate", "speed"], "--store-rate"), (["--store-rate", "*=3000"], "rates['*']")):
        assert main(["run", str(EXAMPLE), "--out", str(tmp_path / "bad"), "--quiet", *bad]) == 2
        assert flag in capsys.readouterr().err
    assert not (tmp_path / "bad" / "results.h5").exists()


def test_a_run_refused_before_it_starts_leaves_the_file_it_would_replace(tmp_path):
    sys_ = two_inertia()
    path = tmp_path / "keep.h5"
    first = simulate(sys_, 0.1, 1000.0, solver="rk4", inputs=TORQUE, recording=Recording(path))
    kept = first["l.speed"].copy()
    with pytest.raises(InputError, match="nothing.J"):
        simulate(sys_, 0.1, 1000.0, solver="rk4", params={"nothing.J": 1.0}, recording=Recording(path))
    with pytest.raises(InputError, match="t_end"):
        simulate(sys_, float("nan"), 1000.0, solver="rk4", recording=Recording(path))
    np.testing.assert_array_equal(Results.load(path)["l.speed"], kept)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_chunks_compressed_in_the_background_are_what_hdf5_s_own_filters_decode(tmp_path, dtype):
    """The writer's gzip chunks are shuffled and deflated on threads and written raw (DeflateChunks); HDF5's
    own filter pipeline must read them back to the same numbers, for blocks that straddle chunks and a
    partial last chunk, and a file written by h5py's own filters must hold the same values."""
    from workbench.result_file import DeflateChunks, ResultWriter

    rng = np.random.default_rng(7)
    n, chunk = 5 * 1000 + 321, 1000
    data = np.cumsum(rng.standard_normal((n, 3)), axis=0)
    channels = [("a", "N"), ("b", "m"), ("c", "rad")]
    w = ResultWriter(tmp_path / "bg.h5", None, channels, 100.0, dtype=dtype, chunk=chunk, compression="gzip")
    assert all(isinstance(s, DeflateChunks) for s in w.sinks)
    for i0 in range(0, n, 777):  # blocks that do not line up with the chunks
        w.append(data[i0 : i0 + 777])
    w.close({})
    with h5py.File(tmp_path / "bg.h5", "r") as f:
        d = f["channels/step1"]
        assert d.compression == "gzip" and d.shuffle and d.chunks == (chunk, 1)
        back = d[...]
    np.testing.assert_array_equal(back, data.astype(dtype))
    with h5py.File(tmp_path / "plain.h5", "w") as f:  # h5py's own filters, for the stored sizes
        f.create_dataset(
            "x", data=data.astype(dtype), chunks=(chunk, 1), compression="gzip", compression_opts=1, shuffle=True
        )
        plain = f["x"].id.get_storage_size()
    with h5py.File(tmp_path / "bg.h5", "r") as f:
        ours = f["channels/step1"].id.get_storage_size()
    # compressed as much, within a few %: ISA-L's level-1 deflate stores a little more than zlib's level 1 (3 %
    # here, 5 % on the start-up's channels), the padded last chunk a little more (the values read back above
    # show that the bytes were shuffled as the dataset declares)
    assert plain <= ours <= 1.08 * plain


def test_an_abandoned_background_writer_keeps_the_rows_it_wrote_and_no_zeros(tmp_path):
    """The extent grows as chunks are written: a writer abandoned with chunks still queued holds the rows of
    the chunks it wrote (those already compressed), never a stretch of unwritten zeros."""
    from workbench.result_file import ResultWriter

    data = np.arange(1.0, 2501.0)[:, None] * np.array([[1.0, -2.0]])
    w = ResultWriter(tmp_path / "a.h5", None, [("a", "N"), ("b", "N")], 100.0, chunk=100, compression="gzip")
    w.append(data)  # 25 full chunk rows: all but the last IN_FLIGHT written, those wait for abandon
    for _, _, futures in w.sinks[0].queue:
        for f in futures:
            f.result()  # compressed, not yet written
    w.abandon()
    with h5py.File(tmp_path / "a.h5", "r") as f:
        back = f["channels/step1"][...]
    assert back.shape == (2500, 2)
    np.testing.assert_array_equal(back, data)


def test_float32_storage_beyond_its_range_is_inf_without_a_warning(tmp_path):
    """As HDF5's own conversion does (the background writer casts with numpy, which would warn)."""
    import warnings

    from workbench.result_file import ResultWriter

    w = ResultWriter(tmp_path / "o.h5", None, [("a", "N")], 100.0, dtype="float32", chunk=10, compression="gzip")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w.append(np.array([[1.0], [1e300], [-1e300]] * 5))
        w.close({})
    with h5py.File(tmp_path / "o.h5", "r") as f:
        back = f["channels/step1"][...]
    np.testing.assert_array_equal(back[:3, 0], np.array([1.0, np.inf, -np.inf], dtype=np.float32))


def test_the_record_s_background_prefault_keeps_what_the_run_wrote(tmp_path):
    """MADV_POPULATE_WRITE maps pages without touching them: rows already written stay, the rest reads zero, and
    every page of the (n × ny) column-major record is mapped after it (the resident size grows by the record's
    bytes), for a row count that is no multiple of the prefault's step."""
    import mmap

    from workbench.solvers.recording import MADV_POPULATE_WRITE, PREFAULT_ROWS, prefault_columns

    if not hasattr(mmap, "MADV_NOHUGEPAGE"):
        pytest.skip("no madvise on this platform")
    probe = mmap.mmap(-1, mmap.PAGESIZE, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    try:
        probe.madvise(MADV_POPULATE_WRITE)
    except OSError:
        pytest.skip("a kernel without MADV_POPULATE_WRITE (Linux < 5.14): the run touches its pages itself")
    n, ny = PREFAULT_ROWS + 12345, 5
    mapped = mmap.mmap(-1, n * ny * 8, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    rec = np.frombuffer(mapped, dtype=np.float64).reshape((n, ny), order="F")
    rec[100:300, 3] = np.arange(200.0) + 0.5  # what the run wrote before the prefault got there

    def resident_kib() -> int:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        pytest.skip("no /proc/self/status")

    before = resident_kib()
    prefault_columns(mapped, rec.ctypes.data, n, ny)
    grown = resident_kib() - before
    np.testing.assert_array_equal(rec[100:300, 3], np.arange(200.0) + 0.5)
    rec[100:300, 3] = 0.0
    assert not rec.any()
    assert grown >= 0.9 * n * ny * 8 / 1024  # the pages are mapped (a kernel without the advice maps none)


def test_small_reads_through_the_chunk_cache_are_the_file_s_samples(tmp_path, monkeypatch):
    """Reads of a few chunks (a value at a time, short windows) are served from decoded chunks: every range,
    inside a chunk, across chunk borders, at the end of the data and in a window of the run, equals the stored
    samples; the cache stays within its bound; a returned block may be changed without changing the cache."""
    from workbench import result_file
    from workbench.result_file import FileChannels, ResultWriter

    rng = np.random.default_rng(5)
    n, chunk = 2345, 100
    data = np.cumsum(rng.standard_normal((n, 2)), axis=0)
    w = ResultWriter(tmp_path / "c.h5", None, [("a", "N"), ("b", "m")], 100.0, chunk=chunk, compression="gzip")
    w.append(data)
    w.close({})
    monkeypatch.setattr(result_file, "CHUNK_CACHE_BYTES", 5 * chunk * 8)  # five chunks
    files = FileChannels(tmp_path / "c.h5", None)
    for _ in range(300):
        k0 = int(rng.integers(0, n))
        k1 = k0 + int(rng.integers(0, 4 * chunk + 50))  # some beyond the cache's reach, some beyond the end
        name, col = ("a", 0) if rng.random() < 0.5 else ("b", 1)
        np.testing.assert_array_equal(files.read(name, k0, k1), data[k0:k1, col])
        assert files.cached_chunks() <= 5
    block = files.read("a", 10, 20)
    block[:] = 0.0
    np.testing.assert_array_equal(files.read("a", 10, 20), data[10:20, 0])
    window = files.windowed(1234, 2000)
    np.testing.assert_array_equal(window.read("b", 5, 170), data[1239:1404, 1])
    np.testing.assert_array_equal(window.read("b"), data[1234:2000, 1])
