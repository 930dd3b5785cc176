"""Streaming decimation through a linear-phase anti-alias filter, for channels stored at a lower rate.

A channel recorded at the run's output rate ``fs`` and stored at ``fs / q``
(``q`` a whole number) is filtered by a symmetric FIR low-pass (Kaiser window,
:func:`anti_alias_taps`) and every ``q``-th filtered sample is kept. The filter
is applied *centred*: stored sample ``j`` is

    y[j] = Σ_{i=-M..M} h[i] · x[j q + i],

so it sits at the time ``j q / fs`` of the input grid with no delay (a
linear-phase filter's delay of M samples is taken back by waiting for M samples
of look-ahead). Before the first and after the last sample the input is held at
its first and last value. Only the kept outputs are computed (a polyphase
evaluation), block by block as the run delivers samples, so memory is bounded by
one block plus the filter length, not by the run's length.

Design: pass band up to ``PASS_FRACTION`` of the new Nyquist frequency
``fs / (2 q)`` with ripple and stop band from the new Nyquist frequency on,
attenuated by at least ``ATTENUATION_DB``: what is folded back onto the pass
band is below -80 dB. Between the pass band's edge and the new Nyquist frequency
the response falls (the transition band), so content there is attenuated, not
aliased.
"""

from __future__ import annotations

import numpy as np

PASS_FRACTION = 0.8
"""Pass band edge as a fraction of the new Nyquist frequency."""
ATTENUATION_DB = 80.0
"""Stop-band attenuation from the new Nyquist frequency on, dB."""


def anti_alias_taps(q: int) -> np.ndarray:
    """Symmetric FIR taps (odd length 2M+1, unit DC gain) for decimation by the whole number ``q`` >= 2.

    Kaiser window (:func:`scipy.signal.kaiserord`) for :data:`ATTENUATION_DB`
    over the transition band from :data:`PASS_FRACTION` of the new Nyquist
    frequency to the new Nyquist frequency.
    """
    from scipy.signal import firwin, kaiserord

    if int(q) != q or q < 2:
        raise ValueError(f"decimation factor must be a whole number >= 2, got {q!r}")
    width = (1.0 - PASS_FRACTION) / q  # transition width relative to the input's Nyquist frequency
    numtaps, beta = kaiserord(ATTENUATION_DB, width)
    numtaps |= 1  # odd: a centred, type-I linear-phase filter
    cutoff = 0.5 * (1.0 + PASS_FRACTION) / q  # middle of the transition band, relative to the input's Nyquist
    return firwin(numtaps, cutoff, window=("kaiser", beta))


class Decimator:
    """Decimate blocks of ``n_channels`` channels by ``q`` as they arrive (module docstring).

    ``push(block)`` takes the next rows (samples × channels) and returns the
    stored samples that became complete; ``finish()`` returns the rest, holding
    the last input value beyond the end. ``q = 1`` passes samples through.
    """

    def __init__(self, q: int, n_channels: int):
        self.q = int(q)
        self.taps = anti_alias_taps(self.q) if self.q > 1 else np.ones(1)
        self.M = (len(self.taps) - 1) // 2
        self.n_channels = int(n_channels)
        self.buf = np.empty((0, self.n_channels))
        self.start = 0  # input index of buf[0]
        self.received = 0  # input samples pushed so far
        self.emitted = 0  # stored samples returned so far

    def _outputs(self, last: int) -> np.ndarray:
        """Stored samples j = emitted, … whose window reaches no further than input index ``last``."""
        j_end = (last - self.M) // self.q + 1  # j q + M <= last
        j_end = min(j_end, -(-self.received // self.q))  # no stored sample beyond the input's end
        n = j_end - self.emitted
        if n <= 0:
            return np.empty((0, self.n_channels))
        if self.q == 1:
            out = self.buf[self.emitted - self.start : j_end - self.start]
        else:
            L = len(self.taps)
            first = self.emitted * self.q - self.M - self.start  # buf index of the first window's start
            stop = first + (n - 1) * self.q + 1
            windows = np.lib.stride_tricks.sliding_window_view(self.buf, L, axis=0)[first : stop : self.q]
            out = windows @ self.taps  # (n, channels): y[j] = Σ_i h[i] x[jq - M + i]
        self.emitted = j_end
        keep_from = self.emitted * self.q - self.M  # the next window's first input index
        drop = max(0, keep_from - self.start)
        if drop:
            self.buf = self.buf[drop:]
            self.start += drop
        return np.array(out)

    def push(self, block: np.ndarray) -> np.ndarray:
        """Append input rows (m × channels); return the stored rows now complete (k × channels)."""
        block = np.asarray(block, dtype=float).reshape(-1, self.n_channels)
        if not len(block):
            return np.empty((0, self.n_channels))
        if self.received == 0:  # hold the first value before the start
            self.buf = np.repeat(block[:1], self.M, axis=0)
            self.start = -self.M
        self.buf = np.concatenate([self.buf, block]) if len(self.buf) else block.copy()
        self.received += len(block)
        return self._outputs(self.received - 1)

    def finish(self) -> np.ndarray:
        """The remaining stored rows, holding the last input value beyond the end."""
        if self.received == 0:
            return np.empty((0, self.n_channels))
        self.buf = np.concatenate([self.buf, np.repeat(self.buf[-1:], self.M, axis=0)])
        return self._outputs(self.received - 1 + self.M)

    @staticmethod
    def stored_length(n: int, q: int) -> int:
        """Stored samples of a channel of ``n`` input samples decimated by ``q``: indices 0, q, 2q, … < n."""
        return -(-int(n) // int(q))
