"""Blend-space weight kernels (numba): clamped RBF weights and the damped Newton solve for the
RBF query whose blend produces a target (see `locomotion.blend.blend_space`)."""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def _rbf_weights(out_w, x, centre, scale, samples_z, linear, radial, width, z):
    """Clamped, renormalised RBF weights (K,) at feature vector x (k,); z is (k,) scratch.
    Same maths as blend_space.RBFWeights: affine least-squares part plus Gaussian RBFs."""
    K, k = out_w.shape[0], x.shape[0]
    for d in range(k):
        z[d] = (x[d] - centre[d]) / scale[d]
    for i in range(K):
        out_w[i] = linear[0, i]
        for d in range(k):
            out_w[i] += z[d] * linear[d + 1, i]
    for j in range(K):
        r2 = 0.0
        for d in range(k):
            r2 += (z[d] - samples_z[j, d]) ** 2
        g = math.exp(-r2 / (width * width))
        for i in range(K):
            out_w[i] += g * radial[j, i]
    total = 0.0
    for i in range(K):
        out_w[i] = max(out_w[i], 0.0)
        total += out_w[i]
    for i in range(K):
        out_w[i] = out_w[i] / total if total > 0.0 else 1.0 / K


@njit(cache=True)
def _produced_error(out_e, w, target, scale, durations, disp, turns, synced, columns):
    """(target - what a blend with weights w produces) / scale on the space's columns
    (0 speed, 1 turn rate, 2 direction, 3/4 velocity left/forward); see blend_features."""
    K = w.shape[0]
    ws, wsum, period, tx, tz, turn = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(K):
        if synced[i]:
            ws += w[i]
            period += w[i] * durations[i]
    period = period / ws if ws > 0.0 else 1.0
    for i in range(K):
        share = w[i] if synced[i] else w[i] * period / durations[i]
        tx += share * disp[i, 0]
        tz += share * disp[i, 1]
        turn += share * turns[i]
    vx, vz = tx / period, tz / period
    for d in range(columns.shape[0]):
        c = columns[d]
        f = (math.sqrt(vx * vx + vz * vz) if c == 0 else turn / period if c == 1
             else math.atan2(vx, vz) if c == 2 else vx if c == 3 else vz)
        out_e[d] = (target[d] - f) / scale[d]


@njit(cache=True)
def _solve_small(a, b, out):
    """out = a^-1 b for a small (k, k) system (Gaussian elimination, partial pivoting; a and b
    are overwritten)."""
    k = b.shape[0]
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        for j in range(k):
            a[c, j], a[p, j] = a[p, j], a[c, j]
        b[c], b[p] = b[p], b[c]
        for r in range(c + 1, k):
            f = a[r, c] / a[c, c]
            for j in range(c, k):
                a[r, j] -= f * a[c, j]
            b[r] -= f * b[c]
    for c in range(k - 1, -1, -1):
        s = b[c]
        for j in range(c + 1, k):
            s -= a[c, j] * out[j]
        out[c] = s / a[c, c]


@njit(cache=True)
def _levenberg_marquardt(dx, jac, e, a, g):
    """dx = (J^T J + 1e-6 I)^-1 J^T e: a Newton step that stays finite where clamped weights
    leave a direction flat (singular J). a (k, k) and g (k,) are scratch."""
    k = e.shape[0]
    for i in range(k):
        g[i] = 0.0
        for r in range(k):
            g[i] += jac[r, i] * e[r]
        for j in range(k):
            a[i, j] = 1e-6 if i == j else 0.0
            for r in range(k):
                a[i, j] += jac[r, i] * jac[r, j]
    _solve_small(a, g, dx)


@njit(cache=True)
def blend_space_into(out_w, x, targets, low, high, centre, scale, samples_z, linear, radial,
                     width, durations, disp, turns, synced, columns, iterations):
    """Weights out_w (N, K) whose blend produces targets (N, k): per row, damped Newton
    (Levenberg-Marquardt on a finite-difference Jacobian, backtracking) on the RBF query x
    (N, k), which holds the starting guess on entry and the solution on exit, kept in the box
    [low, high]. Rows are independent, so a batch gives each row's single-target result."""
    N, K, k = out_w.shape[0], out_w.shape[1], x.shape[1]
    w, z = np.empty(K), np.empty(k)
    e, e2, probe = np.empty(k), np.empty(k), np.empty(k)
    jac, a, g, dx = np.empty((k, k)), np.empty((k, k)), np.empty(k), np.empty(k)
    for n in range(N):
        xn, t = x[n], targets[n]
        _rbf_weights(w, xn, centre, scale, samples_z, linear, radial, width, z)
        _produced_error(e, w, t, scale, durations, disp, turns, synced, columns)
        for _ in range(iterations):
            err = 0.0
            for d in range(k):
                err = max(err, abs(e[d]))
            if err < 1e-7:
                break
            for j in range(k):  # finite differences, stepping inwards so probes stay inside
                h = 1e-6 * scale[j] if xn[j] + 1e-6 * scale[j] <= high[j] else -1e-6 * scale[j]
                probe[:] = xn
                probe[j] += h
                _rbf_weights(w, probe, centre, scale, samples_z, linear, radial, width, z)
                _produced_error(e2, w, t, scale, durations, disp, turns, synced, columns)
                for i in range(k):
                    jac[i, j] = (e[i] - e2[i]) / (h / scale[j])
            _levenberg_marquardt(dx, jac, e, a, g)
            big = 0.0
            for d in range(k):
                big = max(big, abs(dx[d]))
            cap = min(1.0, 0.5 / big) if big > 0.0 else 1.0
            e_now = 0.0
            for d in range(k):
                e_now += e[d] * e[d]
            alpha, moved = 1.0, False
            for _b in range(5):  # backtrack until the error drops
                for d in range(k):
                    probe[d] = min(max(xn[d] + alpha * cap * dx[d] * scale[d], low[d]), high[d])
                _rbf_weights(w, probe, centre, scale, samples_z, linear, radial, width, z)
                _produced_error(e2, w, t, scale, durations, disp, turns, synced, columns)
                e_new = 0.0
                for d in range(k):
                    e_new += e2[d] * e2[d]
                if e_new < e_now:
                    xn[:] = probe
                    e[:] = e2
                    moved = True
                    break
                alpha *= 0.5
            if not moved:
                break
        _rbf_weights(out_w[n], xn, centre, scale, samples_z, linear, radial, width, z)
