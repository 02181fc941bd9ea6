"""Hand-fused compiled loop of the proposed controller: the speed ceiling for the benchmarks.

Everything of one Experiment 1 run (RK4 plant with the disturbance (4.7), posture error, the
adaptive observer (3.6)/(3.22)/(3.23), the controller (3.29) with a boundary layer, logging of
the same arrays as the engine) written as one numba function on scalars, with no calls, no
slices and no allocation in the loop. The disturbance comes, as in the engine, from the table of
stage-time samples of :func:`etsmc.signals.sample_stages`, which the benchmark times with it. It
is a benchmark reference only: the library never calls it, and ``benchmarks/run.py`` checks that
it computes the same trajectory as the engine.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, fastmath=False, error_model="numpy")
def fused(n, dt, q0, ref, c, lam, beta1, beta2, k, ks, lam_s, width, kap1, kap2, mu1, r0, mu2,
          mu3, eps, sat_k, sat_iota, z0, dist, q_log, E_log, V_log, s_log, d_log,
          dh_log, r_log):
    xi, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    q1c = -(a2 / xi**2 + a5)
    q1l = a2 * (2.0 / xi + 1.0) + a4 * a5
    x, y, th = q0[0], q0[1], q0[2]
    z = z0.copy()
    phis = np.empty(2)
    sats = np.empty(2)
    rr = np.empty(2)
    dh = np.empty(2)
    kx = np.empty(4)
    ky = np.empty(4)
    kt = np.empty(4)
    for kk in range(n):
        t = kk * dt
        xr, yr, thr, vr, wr, dwr = ref[kk, 0], ref[kk, 1], ref[kk, 2], ref[kk, 3], ref[kk, 4], ref[kk, 6]
        cs, sn = math.cos(th), math.sin(th)
        dx, dy = xr - x, yr - y
        Ex, Ey = cs * dx + sn * dy, -sn * dx + cs * dy
        Et = (thr - th + math.pi) % (2 * math.pi)
        if Et == 0.0:
            Et = 2 * math.pi
        Et -= math.pi
        ay = abs(Ey)
        sg = 1.0 if Ey > 0 else (-1.0 if Ey < 0 else 0.0)
        if ay < xi:
            fy, piy = q1c * ay * ay + q1l * ay, 2 * q1c * ay + q1l
        elif ay < 1.0:
            fy, piy = a2 * (ay + 1) + a1 * math.sin(ay) ** 2, a1 * math.sin(2 * ay) + a2
        else:
            fy, piy = a3 * ay ** (2 / 3), (2 / 3) * a3 * ay ** (-1 / 3)
        psiy = sg * fy
        s1, s2 = Ex - lam * wr * psiy, Et
        b = Ey + lam * wr * Ex * piy
        g1 = vr * math.cos(Et) - lam * wr * piy * vr * math.sin(Et) - lam * dwr * psiy
        g2 = wr
        # observer terms (the scratch arrays are allocated once, outside the loop)
        e = (s1 - z[0], s2 - z[1])
        for i in range(2):
            ei = e[i]
            ae = abs(ei)
            se = 1.0 if ei > 0 else (-1.0 if ei < 0 else 0.0)
            if ae < xi:
                fe = q1c * ae * ae + q1l * ae
            elif ae < 1.0:
                fe = a2 * (ae + 1) + a1 * math.sin(ae) ** 2
            else:
                fe = a3 * ae ** (2 / 3)
            phis[i] = se * fe
            sig_ = ei + z[2 + i]
            if abs(sig_) >= sat_iota:
                sats[i] = 1.0 if sig_ > 0 else -1.0
            else:
                sats[i] = math.tanh(sat_k * sig_ / (2 * (sat_iota**2 - sig_**2)))
            rr[i] = r0[i] + z[6 + i]
            dh[i] = kap1[i] * phis[i] + kap2[i] * sats[i] + rr[i] * sats[i]
        dh1, dh2 = -dh[0] - b * dh[1], -dh[1]
        # controller
        ns = math.sqrt(s1 * s1 + s2 * s2)
        sm = ks * ks / (ks * ns + math.exp(-lam_s * t))
        w1 = min(1.0, max(-1.0, s1 / width))
        w2 = min(1.0, max(-1.0, s2 / width))
        u1 = g1 + beta1 * w1 + k * s1 + sm * s1
        u2 = g2 + beta2 * w2 + k * s2 + sm * s2
        v = (u1 + b * u2) - dh1
        w = u2 - dh2
        d1, d2 = dist[0, kk, 0], dist[1, kk, 0]
        q_log[kk, 0], q_log[kk, 1], q_log[kk, 2] = x, y, th
        E_log[kk, 0], E_log[kk, 1], E_log[kk, 2] = Ex, Ey, Et
        V_log[kk, 0], V_log[kk, 1] = v, w
        s_log[kk, 0], s_log[kk, 1] = s1, s2
        d_log[kk, 0], d_log[kk, 1] = d1, d2
        dh_log[kk, 0], dh_log[kk, 1] = dh1, dh2
        r_log[kk, 0], r_log[kk, 1] = rr[0], rr[1]
        if kk == n - 1:
            break
        # observer update (forward Euler)
        bv1, bv2 = -v + b * w, -w
        zn0 = z[0] + dt * (g1 + bv1 + dh[0])
        zn1 = z[1] + dt * (g2 + bv2 + dh[1])
        for i in range(2):
            z[2 + i] += dt * kap1[i] * phis[i]
            arg = -kap2[i] * sats[i] - rr[i] * sats[i] - z[4 + i]
            zeta = rr[i] - abs(z[4 + i]) / mu3[i] - eps[i]
            for which in range(2):
                val = arg if which == 0 else zeta
                av = abs(val)
                sv = 1.0 if val > 0 else (-1.0 if val < 0 else 0.0)
                if av < xi:
                    fv = q1c * av * av + q1l * av
                elif av < 1.0:
                    fv = a2 * (av + 1) + a1 * math.sin(av) ** 2
                else:
                    fv = a3 * av ** (2 / 3)
                if which == 0:
                    z[4 + i] += dt * mu1[i] * sv * fv
                else:
                    z[6 + i] += -dt * mu2[i] * sv * fv
        z[0], z[1] = zn0, zn1
        # RK4 plant
        for st in range(4):
            ast = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
            # the kinematics depend on the heading only: x and y stages are not needed
            ts = th + (dt * ast * kt[st - 1] if st > 0 else 0.0)
            vv = v + dist[0, kk, st]
            e2 = dist[1, kk, st]
            kx[st], ky[st], kt[st] = vv * math.cos(ts), vv * math.sin(ts), w + e2
        x += dt * (kx[0] + 2 * kx[1] + 2 * kx[2] + kx[3]) / 6
        y += dt * (ky[0] + 2 * ky[1] + 2 * ky[2] + ky[3]) / 6
        th += dt * (kt[0] + 2 * kt[1] + 2 * kt[2] + kt[3]) / 6
    return n
