"""Time signals: sums of a constant and sinusoids, per channel.

Used for the disturbances ``d(t)`` of (2.4) ((4.7), (4.8) and any user profile) and for the
reference velocities ``v_r(t)``, ``omega_r(t)``. A user writes such a signal in a scenario file as
data (constant, and amplitude / angular frequency / phase of each sinusoid); no code is ever
evaluated.

A signal with ``m`` channels and up to ``n`` sinusoids per channel is stored as four arrays:
``offset`` of shape ``(m,)`` and ``amp``, ``freq``, ``phase`` of shape ``(m, n)`` (padded with
zero amplitude). Channel ``i`` is ``offset[i] + sum_j amp[i, j] sin(freq[i, j] t + phase[i, j])``,
``freq`` in rad/s, ``phase`` in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etsmc._kernel import kernel

ANCHOR = 64
"""Block length of :func:`sample_stages`: the phase is evaluated exactly at every block start."""


@kernel
def sample_stages(dt: float, c: np.ndarray, offset: np.ndarray, amp: np.ndarray,
                  freq: np.ndarray, phase: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The signal at every stage time ``t_k + c_i dt`` of the grid ``t_k = k dt``:
    ``out[ch, k, i]`` (shape ``(channels, steps, stages)``) for the tableau nodes ``c``.

    A sinusoid ``a sin(w t + phi)`` is evaluated through the angle-addition formula: with
    ``k = k_0 + m`` in blocks of :data:`ANCHOR` steps, ``sin(w t_k0 + phi)`` and its cosine are
    computed once per block and ``a cos(w (m + c_i) dt)``, ``a sin(w (m + c_i) dt)`` once per run,
    so each value costs two multiplications and an addition instead of a ``sin`` call (the
    ``sin`` calls were about half of the hand-fused benchmark loop's RK4 step), with an error of a
    few units in the last place that does not accumulate (tested against ``numpy.sin`` to 1e-13 of
    the amplitude). ``out`` must be C-contiguous; the loop over a block runs along it.
    """
    m_, n, s = out.shape
    flat = out.reshape(m_, n * s)
    span = ANCHOR * s
    pc = np.empty(span)
    ps = np.empty(span)
    for ch in range(m_):
        row = flat[ch]
        row[:] = offset[ch]
        for j in range(amp.shape[1]):
            a, w = amp[ch, j], freq[ch, j]
            if a == 0.0:
                continue
            for mm in range(ANCHOR):
                for i in range(s):
                    ang = w * ((mm + c[i]) * dt)
                    pc[mm * s + i] = a * math.cos(ang)
                    ps[mm * s + i] = a * math.sin(ang)
            for k0 in range(0, n, ANCHOR):
                arg = w * (k0 * dt) + phase[ch, j]
                sa, ca = math.sin(arg), math.cos(arg)
                base = k0 * s
                for jj in range(min(span, (n - k0) * s)):
                    row[base + jj] += sa * pc[jj] + ca * ps[jj]
    return out


@dataclass(frozen=True)
class Signal:
    """A multi-channel sum of constants and sinusoids (packed arrays, see module docstring)."""

    offset: np.ndarray
    amp: np.ndarray
    freq: np.ndarray
    phase: np.ndarray

    @classmethod
    def from_channels(cls, channels: list[tuple[float, list[tuple[float, float, float]]]]) -> Signal:
        """Build from ``[(constant, [(amplitude, frequency, phase), ...]), ...]``, one per channel."""
        m = len(channels)
        n = max(1, max(len(sins) for _, sins in channels))
        offset = np.zeros(m)
        amp, freq, phase = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
        for i, (const, sins) in enumerate(channels):
            offset[i] = const
            for j, (a, w, ph) in enumerate(sins):
                amp[i, j], freq[i, j], phase[i, j] = a, w, ph
        return cls(offset, amp, freq, phase)

    def value(self, t: float) -> np.ndarray:
        """Value at a scalar time; shape ``(m,)``."""
        return self.values(np.array([float(t)]))[0]

    def rate(self, t: float) -> np.ndarray:
        """Derivative at a scalar time; shape ``(m,)``."""
        return self.rates(np.array([float(t)]))[0]

    def values(self, t: np.ndarray) -> np.ndarray:
        """Values on a time grid; shape ``(len(t), m)``."""
        arg = self.freq[None] * t[:, None, None] + self.phase[None]
        return self.offset[None] + np.sum(self.amp[None] * np.sin(arg), axis=2)

    def rates(self, t: np.ndarray) -> np.ndarray:
        """Derivatives on a time grid; shape ``(len(t), m)``."""
        arg = self.freq[None] * t[:, None, None] + self.phase[None]
        return np.sum((self.amp * self.freq)[None] * np.cos(arg), axis=2)

    def bound(self) -> np.ndarray:
        """Upper bound ``|offset| + sum |amp|`` of each channel (Assumption 3's ``delta_1i``)."""
        return np.abs(self.offset) + np.sum(np.abs(self.amp), axis=1)

    def rate_bound(self) -> np.ndarray:
        """Upper bound ``sum |amp * freq|`` of each channel's derivative (``delta_2i``)."""
        return np.sum(np.abs(self.amp * self.freq), axis=1)

    @property
    def is_constant(self) -> bool:
        """True when no sinusoid has a non-zero amplitude and frequency."""
        return not np.any((self.amp != 0.0) & (self.freq != 0.0))
