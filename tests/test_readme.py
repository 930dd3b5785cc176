"""The README's Python block runs as written and prints what its comments say."""

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_block() -> str:
    text = README.read_text()
    section = text[text.index("## Python") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_readme_python_block(in_tmp):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(python_block(), str(README), "exec"), {"__name__": "readme"})
    lines = out.getvalue().splitlines()
    # flywheel: (2 N m * (1 s - 0.05 s)) / (0.01 + 0.25) kg m² after the ramp
    speed, unit = lines[0].split()
    assert float(speed) == pytest.approx(1.9 / 0.26, rel=2e-3) and unit == "rad/s"
    # shaft mode: sqrt(c (1/J1 + 1/J2)) / 2 pi with J2 = 0.25, the run's override (snapshot reads the run's parameters)
    assert lines[1].startswith("rigid-body 0.0 Hz")
    f_shaft = (500.0 * (1 / 0.01 + 1 / 0.25)) ** 0.5 / (2 * 3.141592653589793)
    assert lines[2] == f"oscillatory {f_shaft:.1f} Hz"
    assert float(lines[3]) == pytest.approx(4.0, rel=1e-9)
    assert 150.0 < float(lines[4]) < 250.0  # rpm at 0.3 s of the 2300 rpm/s ramp (lags it while magnetising)
    f0 = float(re.search(r"f_n = ([0-9.]+) Hz", lines[5]).group(1))
    assert f0 == pytest.approx(468.0, rel=2e-3)  # the own-load calibration's fitted point (reports/kinelectric-eigen)
    assert (in_tmp / "flywheel.h5").exists() and (in_tmp / "flywheel.mat").exists()
