"""Fused element-wise passes of the bound-constrained CG iteration (``solver._solve_cg``).

Profiling the numpy version at 64×64 cells showed ~25 array passes per iteration costing as much as the FFT
products (~100 µs per iteration on the reference machine); each function below replaces several of them
with one or two loops. All arrays are flat, contiguous float64 (bool for masks); nothing is parallel.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def gap_state(h, u, p, force_ctrl, approach, a00, proportioning, d, r, free):
    """Deformed gap and residuals for the current iterate.

    Writes d = h + u − δ, the free mask (contact set, plus the exterior cells with d < 0 when their
    violation exceeds ``proportioning`` × the contact-set residual) and r = d on the free cells, 0 elsewhere.
    δ is ``approach``, or for force control the mean of h + u over the contact set.
    Returns (δ, p_max, max|min(p, d/a00)|, n_contact, n_free, expand).
    """
    n = h.size
    ncon = 0
    delta = approach
    if force_ctrl:
        s = 0.0
        for i in range(n):
            if p[i] > 0.0:
                s += h[i] + u[i]
                ncon += 1
        if ncon > 0:
            delta = s / ncon
    pmax = 0.0
    res = 0.0
    free_res = 0.0
    viol = 0.0
    ncon = 0
    for i in range(n):
        di = h[i] + u[i] - delta
        d[i] = di
        pi = p[i]
        if pi > pmax:
            pmax = pi
        m = di / a00
        if pi < m:
            m = pi
        if abs(m) > res:
            res = abs(m)
        if pi > 0.0:
            ncon += 1
            if abs(di) > free_res:
                free_res = abs(di)
        elif -di > viol:
            viol = -di
    expand = viol > proportioning * free_res
    nfree = 0
    for i in range(n):
        f = p[i] > 0.0 or (expand and d[i] < 0.0)
        free[i] = f
        if f:
            r[i] = d[i]
            nfree += 1
        else:
            r[i] = 0.0
    return delta, pmax, res, ncon, nfree, expand


@numba.njit(cache=True, nogil=True)
def direction(z, r, t, free, nfree, force_ctrl, rz_old, restart):
    """Masked, force-projected preconditioned residual z and the new conjugate direction t (in place).

    Returns rz = r·z. With ``restart`` (or rz_old ≤ 0) t = z, else t = z + (rz/rz_old) t, re-projected.
    """
    n = z.size
    mz = 0.0
    if force_ctrl and nfree > 0:
        s = 0.0
        for i in range(n):
            if free[i]:
                s += z[i]
        mz = s / nfree
    rz = 0.0
    for i in range(n):
        if free[i]:
            z[i] -= mz
            rz += r[i] * z[i]
        else:
            z[i] = 0.0
    if restart or not rz_old > 0.0:
        for i in range(n):
            t[i] = z[i]
    else:
        beta = rz / rz_old
        st = 0.0
        for i in range(n):
            if free[i]:
                t[i] = z[i] + beta * t[i]
                st += t[i]
            else:
                t[i] = 0.0
        if force_ctrl and nfree > 0:
            mt = st / nfree
            for i in range(n):
                if free[i]:
                    t[i] -= mt
    return rz


@numba.njit(cache=True, nogil=True)
def step(p, u, t, q, r, neg_idx, neg_dp):
    """Exact line search along t and the projected update (in place).

    τ = (r·t)/(t·A t) with q = A t; p ← max(p − τ t, 0), u ← u − τ q. The cells clipped to zero are listed
    in ``neg_idx[:k]`` with the pressure removed from them in ``neg_dp[:k]``.
    Returns (τ, t·q, k, Σ p).
    """
    n = p.size
    tq = 0.0
    rt = 0.0
    for i in range(n):
        tq += t[i] * q[i]
        rt += r[i] * t[i]
    if not tq > 0.0:
        return 0.0, tq, 0, 0.0
    tau = rt / tq
    k = 0
    ps = 0.0
    for i in range(n):
        u[i] -= tau * q[i]
        pn = p[i] - tau * t[i]
        if pn < 0.0:
            neg_idx[k] = i
            neg_dp[k] = -pn
            k += 1
            pn = 0.0
        p[i] = pn
        ps += pn
    return tau, tq, k, ps


@numba.njit(cache=True, nogil=True)
def add_columns(u, kernel, ny, nx, idx, dp, k):
    """u += Σ_j dp_j A[:, idx_j] for the first k listed cells, A's columns taken from the kernel (2ny−1, 2nx−1)."""
    for m in range(k):
        c = idx[m]
        iy = c // nx
        ix = c - iy * nx
        w = dp[m]
        for jy in range(ny):
            ky = jy - iy + ny - 1
            base = jy * nx
            for jx in range(nx):
                u[base + jx] += w * kernel[ky, jx - ix + nx - 1]


# ---- dense active set on the candidate cells (approach control, ``solver._solve_subset``) -------------------


@numba.njit(cache=True, nogil=True)
def subset_matrix(kernel, wy, wx, ys, xs, series, A):
    """A[i, j] = kernel[ys_i − ys_j + wy − 1, xs_i − xs_j + wx − 1] + series for the listed cells (window
    coordinates ``ys``, ``xs`` of a ``wy × wx`` window whose non-periodic kernel is ``kernel``)."""
    n = ys.size
    for i in range(n):
        yi = ys[i] + wy - 1
        xi = xs[i] + wx - 1
        for j in range(n):
            A[i, j] = kernel[yi - ys[j], xi - xs[j]] + series


@numba.njit(cache=True, nogil=True)
def active_set(A, rhs, C, max_iter, n_simultaneous=0):
    """Kalker's active-set algorithm on a dense SPD matrix: p ≥ 0, d = A p − rhs ≥ 0, p·d = 0.

    ``C`` (bool, modified in place) is the initial contact set. Each iteration solves A_CC p_C = rhs_C by
    Cholesky; Kalker's rule then drops the cells with p < 0, or else adds the exterior cells with d < 0
    (relative tolerance 1e-13 of max p · A_00). The first ``n_simultaneous`` iterations instead drop and add
    in the same step (the primal–dual active-set rule C ← {p − d > 0}), which saves an iteration when a
    start guess (the last time step's area) is off on both sides; Kalker's monotone rule then guarantees
    termination. The fixed point of either rule is the unique solution. Returns (p, iterations, status):
    status 1 converged, −1 iteration limit.
    """
    n = rhs.size
    p = np.zeros(n)
    ci = np.empty(n, dtype=np.int64)
    for it in range(1, max_iter + 1):
        m = 0
        for i in range(n):
            if C[i]:
                ci[m] = i
                m += 1
        if m == 0:  # everything released: restart from all cells that the rigid overlap loads
            any_loaded = False
            for i in range(n):
                C[i] = rhs[i] > 0.0
                any_loaded = any_loaded or C[i]
            if not any_loaded:  # no overlap anywhere: p = 0 is the solution
                return p, it, 1
            continue
        M = np.empty((m, m))
        for a in range(m):
            ia = ci[a]
            for b in range(m):
                M[a, b] = A[ia, ci[b]]
        L = np.linalg.cholesky(M)
        y = np.empty(m)
        for a in range(m):
            s = rhs[ci[a]]
            for b in range(a):
                s -= L[a, b] * y[b]
            y[a] = s / L[a, a]
        x = np.empty(m)
        for a in range(m - 1, -1, -1):
            s = y[a]
            for b in range(a + 1, m):
                s -= L[b, a] * x[b]
            x[a] = s / L[a, a]
        neg = False
        xmax = 0.0
        for a in range(m):
            if x[a] < 0.0:
                neg = True
            elif x[a] > xmax:
                xmax = x[a]
        add = False
        if not neg or it <= n_simultaneous:  # Kalker: adds only once nothing is dropped
            lim = -1e-13 * xmax * A[0, 0]
            for i in range(n):
                if not C[i]:
                    di = -rhs[i]
                    for a in range(m):
                        di += A[i, ci[a]] * x[a]
                    if di < lim:
                        C[i] = True
                        add = True
        if neg:
            for a in range(m):
                if x[a] < 0.0:
                    C[ci[a]] = False
            continue
        if not add:
            p[:] = 0.0
            for a in range(m):
                p[ci[a]] = x[a]
            return p, it, 1
    return p, max_iter, -1


# ---- contact patches: 8-connected components of p > 0 with their statistics (``solver._patches``) --------


@numba.njit(cache=True, nogil=True)
def patch_statistics(p):
    """Label the 8-connected components of ``p > 0`` (row-major scan order of their first cell, as
    ``scipy.ndimage.label`` with a 3 × 3 structure) and return, per patch, the rows of ``stats`` (n, 9):
    Σp, Σp·col, Σp·row, cells, max p, row min, row max + 1, col min, col max + 1."""
    ny, nx = p.shape
    lab = np.zeros((ny, nx), np.int64)
    stack = np.empty(ny * nx, np.int64)
    stats = np.zeros((ny * nx // 2 + 1, 9))
    n = 0
    for r0 in range(ny):
        for c0 in range(nx):
            if not p[r0, c0] > 0.0 or lab[r0, c0] != 0:
                continue
            n += 1
            st = stats[n - 1]
            st[5] = r0
            st[6] = r0 + 1
            st[7] = c0
            st[8] = c0 + 1
            lab[r0, c0] = n
            stack[0] = r0 * nx + c0
            top = 1
            while top > 0:
                top -= 1
                idx = stack[top]
                r = idx // nx
                c = idx - r * nx
                v = p[r, c]
                st[0] += v
                st[1] += v * c
                st[2] += v * r
                st[3] += 1.0
                if v > st[4]:
                    st[4] = v
                if r < st[5]:
                    st[5] = r
                if r + 1 > st[6]:
                    st[6] = r + 1
                if c < st[7]:
                    st[7] = c
                if c + 1 > st[8]:
                    st[8] = c + 1
                for dr in range(-1, 2):
                    rr = r + dr
                    if rr < 0 or rr >= ny:
                        continue
                    for dc in range(-1, 2):
                        cc = c + dc
                        if cc < 0 or cc >= nx:
                            continue
                        if p[rr, cc] > 0.0 and lab[rr, cc] == 0:
                            lab[rr, cc] = n
                            stack[top] = rr * nx + cc
                            top += 1
    return stats[:n].copy()
