"""A new component in at most 15 lines: the shaft example of docs/design.md, run against the analytic two-inertia frequency."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import workbench
from linearize import linearize, operating_point
from workbench import System, simulate
from workbench.components.mechanics import Inertia

DESIGN = Path(__file__).resolve().parents[2] / "docs" / "design.md"


def shaft_source() -> str:
    text = DESIGN.read_text()
    m = re.search(r"<!-- shaft-example -->\s*```python\n(.*?)```\s*<!-- /shaft-example -->", text, re.S)
    assert m, "docs/design.md has no shaft example between its markers"
    return m.group(1)


@pytest.fixture(scope="module")
def Shaft():
    namespace = {k: getattr(workbench, k) for k in ("Block", "Flange", "Variable", "Parameter", "Equations")}
    exec(shaft_source(), namespace)
    return namespace["Shaft"]


def test_the_example_is_at_most_15_lines():
    lines = [ln for ln in shaft_source().splitlines() if ln.strip()]
    assert len(lines) <= 15


def test_two_inertias_on_the_shaft_vibrate_at_the_analytic_frequency(Shaft):
    J1, J2, c = 0.02, 0.05, 3.0e4
    f_analytic = math.sqrt(c * (1 / J1 + 1 / J2)) / (2 * math.pi)  # 214.1 Hz
    sys_ = System(
        [Inertia("motor", J1), Shaft("shaft", c=c), Inertia("load", J2)],
        [("motor.flange", "shaft.a"), ("shaft.b", "load.flange")],
    )
    # linearised: one rigid-body mode and the shaft mode
    modes = linearize(sys_, operating_point(sys_), outputs=[]).modes()
    osc = [m for m in modes if m.frequency_Hz > 0]
    assert len(osc) == 1 and osc[0].frequency_Hz == pytest.approx(f_analytic, rel=1e-9)
    # transient referee: the free vibration after an initial twist, its spectral peak
    fs = 20000.0
    r = simulate(sys_, 0.5, fs, x0={"shaft.twist": 1e-3}, rtol=1e-10, atol=1e-10)
    x = r["shaft.twist"] - np.mean(r["shaft.twist"])
    X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f = np.fft.rfftfreq(x.size, 1 / fs)
    k = int(np.argmax(X))
    a, b, c_ = np.log(X[k - 1 : k + 2])
    f_peak = f[k] + 0.5 * (a - c_) / (a - 2 * b + c_) * (f[1] - f[0])
    assert f_peak == pytest.approx(f_analytic, rel=2e-3)
    # momentum is conserved (no external torque): J1 w1 + J2 w2 = 0
    np.testing.assert_allclose(J1 * r["motor.speed"] + J2 * r["load.speed"], 0.0, atol=1e-9)
