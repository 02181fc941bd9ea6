"""Reference trajectory: a unicycle driven by ``v_r(t)``, ``omega_r(t)`` from ``q_r(0)``.

Section 4: ``x_r' = v_r cos(theta_r)``, ``y_r' = v_r sin(theta_r)``, ``theta_r' = omega_r``; the
article's circle has ``v_r = 0.7`` m/s, ``omega_r = 0.6`` rad/s, ``q_r(0) = 0``.

Constant velocities give the closed-form arc. Other profiles (a constant plus sinusoids,
:mod:`etsmc.signals`) give the heading in closed form, ``theta_r(t) = theta_r(0) + int_0^t
omega_r``, and the position from a dense table built once and cached on the record
(:class:`DensePose`): on nodes ``t_j = j h`` it holds ``x_r``, ``y_r`` (by Gauss-Legendre
quadrature of ``v_r cos theta_r``, ``v_r sin theta_r`` from node to node, exact to rounding) and
their first two derivatives (exact, from the model), and a quintic Hermite polynomial joins two
nodes. Evaluating at any time, on the simulation grid or not, costs the same (one node index, one
polynomial): the online tracker asks for one time per measurement. The table grows by chunks of
:data:`CHUNK_NODES` nodes when a later (or earlier, negative) time is asked for, and each chunk
starts from the previous chunk's end, so the values do not depend on the order of the requests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from etsmc.components.contract import layout
from etsmc.signals import Signal

REF_COLUMNS = ("x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot")
"""Columns of the sampled reference array; shape ``(N, 7)``."""
REF = layout("Ref", *REF_COLUMNS)
"""Offsets of a reference row by name (``ref[REF.omega_r]``), for kernels."""
X_R, Y_R, THETA_R, V_R, OMEGA_R, V_R_DOT, OMEGA_R_DOT = REF
"""The same offsets as module constants."""

NODE_STEP = 0.05
"""Largest node spacing ``h`` of :class:`DensePose`, s."""
NODE_PHASE = 0.1
"""Largest angle the heading or a signal's phase turns from node to node, rad: with the quintic
Hermite's error ``h^6 |x^(6)| / 46080``, about ``2e-11 v_r / (omega + frequency)`` m."""
CHUNK_NODES = 2000
"""Node intervals of one chunk of the table (``100`` s at ``h = 0.05`` s)."""
_GAUSS = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True)
class Reference:
    """Unicycle reference with initial pose ``q0`` and one-channel velocity signals."""

    q0: np.ndarray
    v: Signal
    omega: Signal

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference at the times ``t`` (any order, either sign): array ``(len(t), 7)`` with
        columns :data:`REF_COLUMNS`."""
        t = np.asarray(t, dtype=float)
        if t.shape == (1,):
            return np.array([self.row(float(t[0]))])
        out = np.empty((len(t), 7))
        out[:, V_R] = self.v.values(t)[:, 0]
        out[:, OMEGA_R] = self.omega.values(t)[:, 0]
        out[:, V_R_DOT] = self.v.rates(t)[:, 0]
        out[:, OMEGA_R_DOT] = self.omega.rates(t)[:, 0]
        if self.constant:
            out[:, :3] = _arc(self.q0, float(out[0, V_R]), float(out[0, OMEGA_R]), t)
        else:
            out[:, :3] = self.dense.pose(t)
        return out

    def row(self, t: float) -> tuple[float, ...]:
        """The reference at one time ``t`` (s) as 7 floats (:data:`REF_COLUMNS`): the same
        numbers as :meth:`sample`, in plain floats, for the online tracker's one time a step."""
        v, vd = _scalar_signal(self._terms[0], t)
        w, wd = _scalar_signal(self._terms[1], t)
        if self.constant:
            x, y, th = _arc_at(self.q0, v, w, t)
        else:
            x, y, th = self.dense.pose_at(t)
        return x, y, th, v, w, vd, wd

    @cached_property
    def constant(self) -> bool:
        """Whether both velocities are constant (the closed-form arc)."""
        return self.v.is_constant and self.omega.is_constant

    @cached_property
    def _terms(self) -> tuple[tuple[float, tuple[tuple[float, float, float], ...]], ...]:
        """``(constant, ((amplitude, frequency, phase), ...))`` of ``v`` and ``omega``, floats."""
        return tuple((float(s.offset[0]), tuple(zip(s.amp[0].tolist(), s.freq[0].tolist(),
                                                    s.phase[0].tolist(), strict=True)))
                     for s in (self.v, self.omega))

    @cached_property
    def dense(self) -> DensePose:
        """The pose table of a time-varying profile (module docstring), built as it is used."""
        return DensePose(self.q0, self.v, self.omega)


@dataclass(frozen=True)
class DensePose:
    """``x_r``, ``y_r``, ``theta_r`` of a unicycle whose ``v_r``, ``omega_r`` are sums of
    sinusoids: the heading in closed form, the position from a quintic Hermite table on nodes
    ``j h`` (module docstring). ``chunks`` fills as times are asked for (a cache: it changes no
    value)."""

    q0: np.ndarray
    v: Signal
    omega: Signal
    chunks: dict = field(default_factory=dict, compare=False, repr=False)
    """Chunk index ``c`` -> node table of ``[c N h, (c + 1) N h]``: shape ``(N + 1, 6)``,
    ``x, y, x', y', x'', y''`` (``N`` = :data:`CHUNK_NODES`)."""
    starts: dict = field(default_factory=dict, compare=False, repr=False)
    """Chunk index -> ``(x, y)`` at the chunk's left end (``c >= 0``) or right end (``c < 0``)."""
    _rows: dict = field(default_factory=dict, compare=False, repr=False)
    """Chunk index -> its table as nested lists (for :meth:`pose_at`)."""

    @cached_property
    def h(self) -> float:
        """Node spacing, s: :data:`NODE_STEP`, or less so that neither the heading nor a
        signal's phase turns by more than :data:`NODE_PHASE` between nodes."""
        rate = float(self.omega.bound()[0] + np.max(self.omega.freq) + np.max(self.v.freq))
        return min(NODE_STEP, NODE_PHASE / rate) if rate > 0.0 else NODE_STEP

    def theta(self, t: np.ndarray) -> np.ndarray:
        """``theta_r(t) = theta_r(0) + int_0^t omega_r`` in closed form (Section 4's
        ``theta_r' = omega_r``): ``c t + sum a (cos phi - cos(w t + phi)) / w`` (``a t sin phi``
        for ``w = 0``)."""
        w = self.omega
        a, f, ph = w.amp[0], w.freq[0], w.phase[0]
        moving = f != 0.0
        fs = np.where(moving, f, 1.0)
        tt = t[:, None]
        terms = np.where(moving, a * (np.cos(ph) - np.cos(fs * tt + ph)) / fs, a * np.sin(ph) * tt)
        return float(self.q0[2]) + w.offset[0] * t + np.sum(terms, axis=1)

    def pose(self, t: np.ndarray) -> np.ndarray:
        """Shape ``(len(t), 3)``: ``x_r``, ``y_r`` from the table, ``theta_r`` in closed form."""
        out = np.empty((len(t), 3))
        out[:, 2] = self.theta(t)
        u = t / self.h
        j = np.floor(u).astype(np.int64)
        c = j // CHUNK_NODES
        for ci in np.unique(c):
            sel = c == ci
            table = self._chunk(int(ci))
            i = j[sel] - ci * CHUNK_NODES
            out[sel, :2] = _hermite(table[i], table[i + 1], u[sel] - j[sel], self.h)
        return out

    def pose_at(self, t: float) -> tuple[float, float, float]:
        """``(x_r, y_r, theta_r)`` at one time, in plain floats (the online path of
        :meth:`Reference.row`); agrees with :meth:`pose` to rounding."""
        u = t / self.h
        j = math.floor(u)
        c = j // CHUNK_NODES
        rows = self._rows.get(c)
        if rows is None:  # Python floats, derivatives scaled by h, h^2: no array work per call
            h = self.h
            rows = self._rows[c] = (self._chunk(c) * [1.0, 1.0, h, h, h * h, h * h]).tolist()
        i = j - c * CHUNK_NODES
        p0, p1 = rows[i], rows[i + 1]
        b0, b1, b2, b3, b4, b5 = _basis(u - j)
        x = b0 * p0[0] + b1 * p0[2] + b2 * p0[4] + b3 * p1[0] + b4 * p1[2] + b5 * p1[4]
        y = b0 * p0[1] + b1 * p0[3] + b2 * p0[5] + b3 * p1[1] + b4 * p1[3] + b5 * p1[5]
        th0, rate, terms = self._heading_terms
        th = th0 + rate * t
        for a, f, ph in terms:
            th += a * (math.cos(ph) - math.cos(f * t + ph)) / f if f != 0.0 else \
                a * math.sin(ph) * t
        return x, y, th

    @cached_property
    def _heading_terms(self) -> tuple[float, float, tuple[tuple[float, float, float], ...]]:
        """``theta_r(0)``, ``omega_r``'s constant and its sinusoids, as floats."""
        w = self.omega
        return float(self.q0[2]), float(w.offset[0]), tuple(zip(
            w.amp[0].tolist(), w.freq[0].tolist(), w.phase[0].tolist(), strict=True))

    def _chunk(self, c: int) -> np.ndarray:
        """The node table of chunk ``c`` (built, with every chunk between it and 0 that is
        still missing, on the first request)."""
        if c not in self.chunks:
            self.chunks[c] = self._build(c)[0]
        return self.chunks[c]

    def _start(self, c: int) -> tuple[float, float]:
        """``(x, y)`` where chunk ``c`` starts: ``q_r(0)`` for chunks 0 and -1, else the end of
        the chunk next to it towards 0 (its table is not kept)."""
        first, out = (0, 1) if c >= 0 else (-1, -1)
        if c == first:
            return float(self.q0[0]), float(self.q0[1])
        if c in self.starts:
            return self.starts[c]
        k = c - out
        while k != first and k not in self.starts:  # the known start nearest to c
            k -= out
        while k != c:  # then outwards, chunk by chunk (a time jump: their tables are not kept)
            table = self.chunks.get(k)
            end = self._build(k)[1] if table is None else \
                tuple(table[-1 if k >= 0 else 0, :2].tolist())
            k += out
            self.starts[k] = end
        return self.starts[c]

    def _build(self, c: int) -> tuple[np.ndarray, tuple[float, float]]:
        """Chunk ``c``'s table and its far end ``(x, y)`` (right end for ``c >= 0``)."""
        n, h = CHUNK_NODES, self.h
        nodes = (c * n + np.arange(n + 1)) * h
        x, w = _GAUSS
        mid, half = (nodes[:-1] + nodes[1:]) / 2.0, np.diff(nodes) / 2.0
        q = (mid[:, None] + half[:, None] * x[None]).ravel()
        vq, thq = self.v.values(q)[:, 0], self.theta(q)
        steps = np.column_stack([
            half * np.sum(w[None] * (vq * np.cos(thq)).reshape(n, -1), axis=1),
            half * np.sum(w[None] * (vq * np.sin(thq)).reshape(n, -1), axis=1)])
        start = np.array(self._start(c))
        xy = np.empty((n + 1, 2))
        if c >= 0:
            xy[0] = start
            xy[1:] = start + np.cumsum(steps, axis=0)
        else:  # integrated backwards from the chunk's right end
            xy[-1] = start
            xy[:-1] = start - np.cumsum(steps[::-1], axis=0)[::-1]
        v, vd = self.v.values(nodes)[:, 0], self.v.rates(nodes)[:, 0]
        om, th = self.omega.values(nodes)[:, 0], self.theta(nodes)
        cs, sn = np.cos(th), np.sin(th)
        table = np.column_stack([xy, v * cs, v * sn, vd * cs - v * om * sn, vd * sn + v * om * cs])
        end = xy[-1] if c >= 0 else xy[0]
        return table, (float(end[0]), float(end[1]))


def _basis(s):
    """The quintic Hermite basis on ``[0, 1]`` at ``s``: weights of ``p0, h p0', h^2 p0'', p1,
    h p1', h^2 p1''``."""
    s2 = s * s
    s3 = s2 * s
    s4, s5 = s3 * s, s3 * s2
    return (1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5, s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
            0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5), 10.0 * s3 - 15.0 * s4 + 6.0 * s5,
            -4.0 * s3 + 7.0 * s4 - 3.0 * s5, 0.5 * (s3 - 2.0 * s4 + s5))


def _hermite(p0: np.ndarray, p1: np.ndarray, s: np.ndarray, h: float) -> np.ndarray:
    """Quintic Hermite interpolation of ``x, y`` between node rows ``p0``, ``p1`` (shape
    ``(M, 6)``: values, first and second derivatives) at fractions ``s`` (shape ``(M,)``)."""
    b = [bi[:, None] for bi in _basis(s)]
    return (b[0] * p0[:, 0:2] + b[1] * h * p0[:, 2:4] + b[2] * h * h * p0[:, 4:6]
            + b[3] * p1[:, 0:2] + b[4] * h * p1[:, 2:4] + b[5] * h * h * p1[:, 4:6])


def _scalar_signal(terms, t: float) -> tuple[float, float]:
    """Value and rate of one signal channel at ``t``, plain floats."""
    const, sins = terms
    val, rate = const, 0.0
    for a, f, ph in sins:
        arg = f * t + ph
        val += a * math.sin(arg)
        rate += a * f * math.cos(arg)
    return val, rate


def _arc(q0: np.ndarray, v: float, w: float, t: np.ndarray) -> np.ndarray:
    """Closed-form unicycle pose for constant ``v``, ``w``; shape ``(len(t), 3)``."""
    x0, y0, th0 = q0
    th = th0 + w * t
    if abs(w) < 1e-12:
        return np.column_stack([x0 + v * t * np.cos(th0), y0 + v * t * np.sin(th0), th])
    return np.column_stack([x0 + v / w * (np.sin(th) - np.sin(th0)),
                            y0 - v / w * (np.cos(th) - np.cos(th0)), th])


def _arc_at(q0: np.ndarray, v: float, w: float, t: float) -> tuple[float, float, float]:
    """:func:`_arc` at one time, plain floats."""
    x0, y0, th0 = (float(c) for c in q0)
    th = th0 + w * t
    if abs(w) < 1e-12:
        return x0 + v * t * math.cos(th0), y0 + v * t * math.sin(th0), th
    return (x0 + v / w * (math.sin(th) - math.sin(th0)),
            y0 - v / w * (math.cos(th) - math.cos(th0)), th)
