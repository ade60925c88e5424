"""The dense non-symmetric eigen-solution of the complex-mode stage, by direct LAPACK calls.

``scipy.linalg.eig`` (LAPACK ``dgeev``) returns every component of every eigenvector. The complex-mode stage
only needs the top half of the state vector (the displacement part, :func:`sim_core.track.modal.complex_modes`),
so :func:`eig_top_rows` runs ``dgeev``'s steps itself and carries only those rows through the QR iteration:

1. ``dgehrd``: Hessenberg form H = Qᵀ S Q, and ``dormhr`` for the rows ``0 … n_rows−1`` of Q;
2. ``dlaqr0`` (the multishift QR with aggressive early deflation that ``dhseqr``/``dgeev`` use): real Schur
   form T = Zᵀ S Z, accumulating the orthogonal transformations into rows ``0 … n_rows−1`` of Z only
   (``ILOZ``/``IHIZ``); the other rows would cost a third of the iteration and are never used;
3. the right eigenvectors Y of T by back-substitution (``dtrevc``'s algorithm, blocked over eigenvectors and
   compiled, :func:`_schur_eigenvectors`), for one member of each conjugate pair; the eigenvectors of S are Z Y,
   of which the first ``n_rows`` rows are a few matrix products.

No balancing (``dgeev`` balances first): the caller's matrix is already scaled (state ``[Ω u; u̇]``). The
result agrees with ``scipy.linalg.eig`` to rounding (test) for such matrices; for badly balanced ones (graded,
or a permuted triangular matrix) the eigenpairs are still backward stable (residual ~ eps ‖S‖), but the
eigenvalues only as accurate as the unbalanced matrix's conditioning allows. Matrices with extreme entries are
scaled as ``dgeev`` does. ``IHIZ = n_rows < IHI`` is outside ``dlaqr0``'s documented ``IHI ≤ IHIZ ≤ N``; the
reference implementation (which scipy's OpenBLAS carries) only touches rows ``ILOZ … IHIZ`` of Z, and Z is
allocated with all n rows anyway, so another LAPACK that updated more rows would stay in bounds and still give
the same leading rows (rows of Z are transformed independently; test: the top rows equal the leading rows of the
full solution). A QR iteration that fails to converge falls back to ``scipy.linalg.eig``. ``dormhr`` and
``dlaqr0`` are not wrapped by ``scipy.linalg.lapack``; they are called through ``scipy.linalg.cython_lapack``'s
exported C functions (the LAPACK scipy itself links; addresses by numba's ``get_cython_function_address``),
with LAPACK's 32-bit integers.
"""

from __future__ import annotations

import ctypes
import functools
import math

import numba
import numpy as np
import scipy.linalg as sla
import scipy.linalg.lapack as lapack
from numba.extending import get_cython_function_address

# dgeev's range for the largest entry, sqrt(safe minimum) / precision (6.7e-139) and its inverse: outside it,
# the matrix is scaled first
_SMLNUM = math.sqrt(np.finfo(float).tiny) / np.finfo(float).eps
_BIGNUM = 1.0 / _SMLNUM

_int_p = ctypes.POINTER(ctypes.c_int)
_dbl_p = ctypes.POINTER(ctypes.c_double)


@functools.cache
def _routine(name: str, argtypes: tuple):
    """A LAPACK routine exported by ``scipy.linalg.cython_lapack``, as a ctypes function."""
    return ctypes.CFUNCTYPE(None, *argtypes)(get_cython_function_address("scipy.linalg.cython_lapack", name))


def _dlaqr0():
    i, d = _int_p, _dbl_p
    return _routine("dlaqr0", (i, i, i, i, i, d, i, d, d, i, i, d, i, d, i, i))


def _dormhr():
    i, d = _int_p, _dbl_p
    return _routine("dormhr", (ctypes.c_char_p, ctypes.c_char_p, i, i, i, i, d, i, d, d, i, d, i, i))


def _i(value: int):
    return ctypes.byref(ctypes.c_int(value))


def _p(a: np.ndarray):
    return a.ctypes.data_as(_dbl_p)


def eig_top_rows(S: np.ndarray, n_rows: int, *, overwrite_a: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ``w`` (m,) of a real square matrix ``S`` — each real one and, of each complex-conjugate pair, the
    member with positive imaginary part (the other is its conjugate, with the conjugate eigenvector) — and rows
    ``0 … n_rows−1`` of their right eigenvectors ``X`` (n_rows, m). Eigenvector scaling is arbitrary.

    ``overwrite_a``: a Fortran-ordered float64 ``S`` may be destroyed (saves a copy). If the QR iteration does
    not converge, the result of :func:`eig_top_rows_reference` (scipy's ``dgeev``) is returned instead, or, when
    ``S`` was overwritten, ``RuntimeError`` is raised.
    """
    S = np.asarray(S, dtype=float)
    n = S.shape[0]
    if S.ndim != 2 or S.shape[1] != n or not 1 <= n_rows <= n:
        raise ValueError(f"need a square matrix and 1 <= n_rows <= n, got shape {S.shape}, n_rows {n_rows}")
    anrm = float(np.max(np.abs(S)))
    if not math.isfinite(anrm):
        raise ValueError("the matrix has NaN or infinite entries")
    if n == 1:
        return S[0, :1].astype(complex), np.ones((1, 1), dtype=complex)
    H = S if overwrite_a and S.flags.f_contiguous else np.array(S, order="F")
    input_kept = H is not S
    # as dgeev: a matrix whose largest entry is outside [_SMLNUM, _BIGNUM] is scaled first (the QR iteration's
    # negligibility tests are absolute near underflow: entries of 1e-295 gave eigenvalues 20 % off, silently;
    # near overflow it did not converge). By a power of 2: exact, and the eigenvectors are unchanged.
    exponent = 0
    if anrm > 0.0 and not _SMLNUM <= anrm <= _BIGNUM:
        exponent = math.frexp(anrm)[1]
        np.ldexp(H, -exponent, out=H)
    lwork = max(int(lapack.dgehrd_lwork(n)[0]), 1)
    H, tau, info = lapack.dgehrd(H, lwork=lwork, overwrite_a=True)
    if info != 0:  # pragma: no cover - only bad arguments
        raise RuntimeError(f"dgehrd failed (info {info})")
    # Z = rows 0 … n_rows−1 of Q = I[:n_rows] Q (dormhr: the reflectors applied from the right; cheaper than
    # forming all of Q with dorghr). Z is stored with leading dimension n although only its first n_rows rows are
    # used: dlaqr0 documents IHIZ >= IHI, and a LAPACK that updated rows beyond IHIZ would then stay inside the
    # array (rows of Z are transformed independently, so the leading rows are right either way). Untouched rows
    # cost no memory (np.zeros maps pages lazily).
    Zfull = np.zeros((n, n), order="F")
    Zfull[np.arange(n_rows), np.arange(n_rows)] = 1.0
    info = ctypes.c_int(0)
    dormhr = _dormhr()
    query = np.zeros(1)
    dormhr(b"R", b"N", _i(n_rows), _i(n), _i(1), _i(n), _p(H), _i(n), _p(tau), _p(Zfull), _i(n), _p(query), _i(-1),
           ctypes.byref(info))  # fmt: skip
    work = np.zeros(max(int(query[0]), n, 1))
    dormhr(b"R", b"N", _i(n_rows), _i(n), _i(1), _i(n), _p(H), _i(n), _p(tau), _p(Zfull), _i(n), _p(work),
           _i(work.size), ctypes.byref(info))  # fmt: skip
    if info.value != 0:  # pragma: no cover - only bad arguments
        raise RuntimeError(f"dormhr failed (info {info.value})")
    _zero_below_subdiagonal(H)
    wr, wi = np.zeros(n), np.zeros(n)
    dlaqr0 = _dlaqr0()
    query = np.zeros(1)
    dlaqr0(_i(1), _i(1), _i(n), _i(1), _i(n), _p(H), _i(n), _p(wr), _p(wi), _i(1), _i(n_rows), _p(Zfull), _i(n),
           _p(query), _i(-1), ctypes.byref(info))  # fmt: skip
    work = np.zeros(max(int(query[0]), n, 1))
    dlaqr0(_i(1), _i(1), _i(n), _i(1), _i(n), _p(H), _i(n), _p(wr), _p(wi), _i(1), _i(n_rows), _p(Zfull), _i(n),
           _p(work), _i(work.size), ctypes.byref(info))  # fmt: skip
    if info.value != 0:
        # dhseqr (inside dgeev) retries a failed small-matrix iteration with dlaqr0; rather than repeat its rescue
        # logic, fall back to scipy's dgeev when the input is still there
        if input_kept:
            return eig_top_rows_reference(S, n_rows)
        raise RuntimeError(f"the QR iteration (LAPACK dlaqr0) did not converge (info {info.value})")
    Z = Zfull[:n_rows]
    _zero_below_subdiagonal(H)  # dlaqr0 may leave rubbish below the first sub-diagonal
    starts, Yr, Yi = _schur_eigenvectors(H, wr, wi, 32)
    # X = Z Y; Y is zero below each eigenvector's block, so each group of columns needs only the leading rows of Z
    m = starts.size
    X = np.empty((n_rows, m), dtype=complex)
    for lo, hi in _column_groups(m, 8):
        rows = min(n, int(starts[hi - 1]) + 2)
        Zg = Z[:, :rows]
        X.real[:, lo:hi] = Zg @ Yr[:rows, lo:hi]
        X.imag[:, lo:hi] = Zg @ Yi[:rows, lo:hi]
    w = np.empty(m, dtype=complex)
    with np.errstate(over="ignore"):  # undoing the scaling can overflow: reported below
        w.real = np.ldexp(wr[starts], exponent)
        w.imag = np.ldexp(np.abs(wi[starts]), exponent)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(X))):  # pragma: no cover - guarded by the scalings
        raise RuntimeError("the eigen-solution overflowed (matrix entries too large or too small)")
    return w, X


def eig_top_rows_reference(S: np.ndarray, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`eig_top_rows` by ``scipy.linalg.eig`` (all rows of every eigenvector: slower; fallback and test
    reference). Pairs are recognised by scipy's exact conjugate ordering (Im > 0 member first)."""
    w, V = sla.eig(np.asarray(S, dtype=float))
    keep = w.imag >= 0.0
    return w[keep], V[:n_rows, keep]


def _column_groups(m: int, k: int) -> list[tuple[int, int]]:
    edges = np.linspace(0, m, min(k, max(m, 1)) + 1).astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _zero_below_subdiagonal(H: np.ndarray) -> None:
    """H[i, j] = 0 for i > j + 1, in place (Fortran order: contiguous column slices)."""
    for j in range(H.shape[1] - 2):
        H[j + 2 :, j] = 0.0


@numba.njit(cache=True)
def _schur_eigenvectors(T, wr, wi, chunk):  # pragma: no cover - compiled
    """Right eigenvectors y of the upper quasi-triangular T (real Schur form, 2 × 2 blocks in LAPACK's standard
    form), T y = λ y, for each real eigenvalue and the member with Im λ > 0 of each pair.

    Returns ``starts`` (m,) (the diagonal position of each eigenvalue's block) and the real and imaginary parts
    ``Yr, Yi`` (n, m) of the eigenvectors (y = 0 below its block). Back-substitution as LAPACK ``dtrevc``
    (same initial vectors of the 2 × 2 blocks, same perturbation ``smin`` of near-singular pivots, rescaling
    against overflow), but for ``chunk`` eigenvectors at a time so that each column of T is read once per chunk
    rather than once per eigenvector (``dtrevc`` is memory-bound: 0.46 s for n = 1574, this 0.19 s; BENCHMARKS.md).
    """
    n = T.shape[0]
    # the diagonal position of each eigenvalue block (1 × 1 real, 2 × 2 complex pair)
    st_all = np.empty(n, np.int64)
    m = 0
    k = 0
    while k < n:
        st_all[m] = k
        m += 1
        k += 2 if (k + 1 < n and T[k + 1, k] != 0.0) else 1
    st = st_all[:m].copy()
    # second[j]: row j is the second row of a 2 × 2 block
    second = np.zeros(n, np.bool_)
    for k in range(n - 1):
        if T[k + 1, k] != 0.0:
            second[k + 1] = True
    Yr = np.zeros((n, m))
    Yi = np.zeros((n, m))
    eps = 2.220446049250313e-16
    smlnum = 2.2250738585072014e-308 * (n / eps)
    big = 1e100  # rescale before any component, or any term of a right-hand-side update, exceeds this
    # cnorm[j] = Σ_{i<j} |T[i, j]| bounds what a component x_j subtracts from each remaining right-hand side
    # (dtrevc's WORK(J)): with |x_j| · cnorm[j] ≤ big no entry exceeds n · big, and x = y / d ≤ big
    # by _divide_scaled
    cnorm = np.zeros(n)
    for j in range(n):
        acc = 0.0
        for i in range(j):
            acc += abs(T[i, j])
        cnorm[j] = acc
    for c0 in range(0, m, chunk):
        c1 = min(m, c0 + chunk)
        nc = c1 - c0
        rr = np.zeros((nc, n))
        ri = np.zeros((nc, n))
        lr = np.empty(nc)
        li = np.empty(nc)
        smin = np.empty(nc)
        for cc in range(nc):
            c = c0 + cc
            k = st[c]
            if k + 1 < n and T[k + 1, k] != 0.0:
                w = wi[k] if wi[k] > 0 else -wi[k]
                lr[cc] = wr[k]
                li[cc] = w
                if abs(T[k, k + 1]) >= abs(T[k + 1, k]):
                    x0r, x0i, x1r, x1i = 1.0, 0.0, 0.0, w / T[k, k + 1]
                else:
                    x0r, x0i, x1r, x1i = -w / T[k + 1, k], 0.0, 0.0, 1.0
                Yr[k, c] = x0r
                Yi[k, c] = x0i
                Yr[k + 1, c] = x1r
                Yi[k + 1, c] = x1i
                for r in range(k):
                    rr[cc, r] = -(T[r, k] * x0r + T[r, k + 1] * x1r)
                    ri[cc, r] = -(T[r, k] * x0i + T[r, k + 1] * x1i)
            else:
                lr[cc] = wr[k]
                li[cc] = 0.0
                Yr[k, c] = 1.0
                for r in range(k):
                    rr[cc, r] = -T[r, k]
            smin[cc] = max(eps * (abs(lr[cc]) + abs(li[cc])), smlnum)
        j = st[c1 - 1] - 1
        while j >= 0:
            two = second[j]
            j0 = j - 1 if two else j
            for cc in range(nc):
                c = c0 + cc
                if st[c] <= j:
                    continue
                lam = complex(lr[cc], li[cc])
                if two:  # rows (j0, j) form a 2 × 2 block of T: (T_block − λ I) x = y, partial pivoting
                    b11 = T[j0, j0] - lam
                    b12 = complex(T[j0, j], 0.0)
                    b21 = complex(T[j, j0], 0.0)
                    b22 = T[j, j] - lam
                    y1 = complex(rr[cc, j0], ri[cc, j0])
                    y2 = complex(rr[cc, j], ri[cc, j])
                    if _abs1(b21) > _abs1(b11):
                        b11, b12, b21, b22 = b21, b22, b11, b12
                        y1, y2 = y2, y1
                    if _abs1(b11) < smin[cc]:
                        b11 = complex(smin[cc], 0.0)
                    f = b21 / b11
                    u22 = b22 - f * b12
                    if _abs1(u22) < smin[cc]:
                        u22 = complex(smin[cc], 0.0)
                    x2, scale = _divide_scaled(y2 - f * y1, u22, big, Yr, Yi, rr, ri, c, cc, j + 1)
                    x1, scale = _divide_scaled(y1 * scale - b12 * x2, b11, big, Yr, Yi, rr, ri, c, cc, j + 1)
                    x2 *= scale
                    xn = max(_abs1(x1), _abs1(x2))
                    if xn > 1.0 and cnorm[j0] + cnorm[j] > big / xn:  # the update below would grow too large
                        _rescale(Yr, Yi, rr, ri, c, cc, j + 1, 1.0 / xn)
                        x1 /= xn
                        x2 /= xn
                    Yr[j0, c] = x1.real
                    Yi[j0, c] = x1.imag
                    Yr[j, c] = x2.real
                    Yi[j, c] = x2.imag
                    x1r, x1i, x2r, x2i = x1.real, x1.imag, x2.real, x2.imag
                    for r in range(j0):
                        rr[cc, r] -= T[r, j0] * x1r + T[r, j] * x2r
                        ri[cc, r] -= T[r, j0] * x1i + T[r, j] * x2i
                else:
                    d = T[j, j] - lam
                    if _abs1(d) < smin[cc]:
                        d = complex(smin[cc], 0.0)
                    x, scale = _divide_scaled(complex(rr[cc, j], ri[cc, j]), d, big, Yr, Yi, rr, ri, c, cc, j + 1)
                    xn = _abs1(x)
                    if xn > 1.0 and cnorm[j] > big / xn:  # the update below would grow too large
                        _rescale(Yr, Yi, rr, ri, c, cc, j + 1, 1.0 / xn)
                        x /= xn
                    Yr[j, c] = x.real
                    Yi[j, c] = x.imag
                    xr, xi = x.real, x.imag
                    for r in range(j):
                        rr[cc, r] -= T[r, j] * xr
                        ri[cc, r] -= T[r, j] * xi
            j = j0 - 1
        for c in range(c0, c1):  # largest component of magnitude 1 (|re| + |im|), as dtrevc
            top = 0.0
            for r in range(n):
                top = max(top, abs(Yr[r, c]) + abs(Yi[r, c]))
            for r in range(n):
                Yr[r, c] /= top
                Yi[r, c] /= top
    return st, Yr, Yi


@numba.njit(cache=True)
def _divide_scaled(y, d, big, Yr, Yi, rr, ri, c, cc, row_from):  # pragma: no cover - compiled
    """x = s y / d with s ≤ 1 chosen so that |x| ≤ big (LAPACK's overflow guard in the back-substitution, also for
    |d| ≥ 1, as y itself may have grown beyond big); when s < 1 eigenvector ``c`` is rescaled by s too
    (:func:`_rescale`). Returns ``(x, s)``."""
    ay = _abs1(y)
    ad = _abs1(d)
    scale = 1.0
    if ay > ad * big:
        scale = (ad * big) / ay
        _rescale(Yr, Yi, rr, ri, c, cc, row_from, scale)
    return (y * scale) / d, scale


@numba.njit(cache=True)
def _rescale(Yr, Yi, rr, ri, c, cc, row_from, scale):  # pragma: no cover - compiled
    """Scale eigenvector ``c``: its finished components (rows ≥ row_from) and its remaining right-hand side."""
    n = Yr.shape[0]
    for r in range(row_from, n):
        Yr[r, c] *= scale
        Yi[r, c] *= scale
    for r in range(row_from):
        rr[cc, r] *= scale
        ri[cc, r] *= scale


@numba.njit(cache=True, inline="always")
def _abs1(z):  # pragma: no cover - compiled
    """|Re z| + |Im z| (LAPACK's cheap modulus for pivot tests)."""
    return abs(z.real) + abs(z.imag)
