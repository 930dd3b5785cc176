"""Building blocks of eigenfrequency reports: mode tables, mode-shape bars, frequency-response plots.

Problem-specific reports compose these; nothing here knows a particular
drivetrain (the body and element groups are the caller's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .drivetrain_modes import ELECTRICAL_POLE, DrivetrainMode

if TYPE_CHECKING:
    from .studies import FrequencyResponse

__all__ = ["markdown_table", "mode_rows", "mode_table", "plot_mode_shapes", "plot_frequency_responses", "body_share"]


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    """Lines of a Markdown table."""
    out = ["| " + " | ".join(str(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


def body_share(mode: DrivetrainMode, prefix: str) -> float:
    """Sum of the kinetic-energy shares of bodies whose name starts with ``prefix`` (e.g. ``'gear.planet'``)."""
    return float(sum(v for k, v in mode.kinetic_energy_share.items() if k.startswith(prefix)))


def mode_rows(
    modes: Sequence[DrivetrainMode],
    bodies: Sequence[str],
    elastic_groups: Sequence[str],
    f_max_Hz: float = math.inf,
    electrical: bool = False,
) -> list[list[str]]:
    """Rows (f, ζ, label, kinetic energy per body group, elastic energy per element group) of the mechanical modes.

    ``bodies`` and ``elastic_groups`` are name prefixes (``"gear.planet"``, ``"gear.sp"``).
    """
    rows = []
    for m in modes:
        if (m.label == ELECTRICAL_POLE and not electrical) or m.frequency_Hz > f_max_Hz:
            continue
        ke = [f"{100 * body_share(m, b):.1f}" for b in bodies]
        pe = [
            f"{100 * sum(v for k, v in m.elastic_energy_share.items() if k.startswith(g)):.1f}" for g in elastic_groups
        ]
        rows.append([f"{m.frequency_Hz:.1f}", f"{m.damping_ratio:.4f}", m.label, *ke, *pe])
    return rows


def mode_table(
    modes: Sequence[DrivetrainMode], bodies: Sequence[str], elastic_groups: Sequence[str], **kw
) -> list[str]:
    """Markdown table of :func:`mode_rows` with a header naming the energy columns."""
    headers = (
        ["f, Hz", "damping ratio", "label"] + [f"KE {b}*, %" for b in bodies] + [f"PE {g}*, %" for g in elastic_groups]
    )
    return markdown_table(headers, mode_rows(modes, bodies, elastic_groups, **kw))


def plot_mode_shapes(
    modes: Mapping[str, DrivetrainMode], path, bodies: Sequence[str] | None = None, title: str | None = None
):
    """Bar chart of body-angle amplitudes (real part, largest = 1) and kinetic-energy shares of some modes.

    ``modes``: caption → mode (e.g. ``{"gear mode, t = 0.2 s": m}``). Writes ``path`` (PNG).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(modes.values()))
    bodies = list(bodies) if bodies is not None else [s.rsplit(".", 1)[0] for s in first.shape if s.endswith(".angle")]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    x = np.arange(len(bodies))
    w = 0.8 / max(len(modes), 1)
    for j, (cap, m) in enumerate(modes.items()):
        amp = [float(np.real(m.shape.get(f"{b}.angle", 0.0))) for b in bodies]
        ke = [100 * m.kinetic_energy_share.get(b, 0.0) for b in bodies]
        a1.bar(x + (j - (len(modes) - 1) / 2) * w, amp, w, label=f"{cap} ({m.frequency_Hz:.0f} Hz)")
        a2.bar(x + (j - (len(modes) - 1) / 2) * w, ke, w, label=cap)
    for a, yl in ((a1, "angle amplitude (largest = 1)"), (a2, "kinetic energy, %")):
        a.set_xticks(x, bodies)
        a.set_ylabel(yl)
        a.axhline(0, color="k", lw=0.5)
        a.grid(axis="y", alpha=0.3)
    a1.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_frequency_responses(responses: Mapping[str, FrequencyResponse], path, title: str | None = None):
    """Bode magnitude/phase of :class:`~linearize.studies.FrequencyResponse` objects (caption → response)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for cap, fr in responses.items():
        a1.loglog(fr.f_Hz, fr.magnitude, label=cap)
        a2.semilogx(fr.f_Hz, fr.phase_deg)
    fr = next(iter(responses.values()))
    a1.set_ylabel(f"|H|, {fr.output_unit}/{fr.input_unit}")
    a2.set_ylabel("phase, deg")
    a2.set_xlabel("frequency, Hz")
    a1.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(which="both", alpha=0.3)
    if title:
        a1.set_title(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
