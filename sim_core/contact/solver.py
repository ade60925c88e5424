"""Normal contact by Kalker's variational method (paper §3.2, eqs. 10–13).

Problem. On a grid of ``ny × nx`` cells (sizes ``dx × dy`` [m]) with the undeformed gap ``h`` [m] at the
cell centres, find cell pressures ``p`` [Pa] and the rigid approach ``δ`` [m] such that the deformed gap

    d_I = h_I − δ + u_I,     u_I = Σ_J A_IJ p_J                                           (eqs. 11, 12)

satisfies d ≥ 0, p ≥ 0, d·p = 0 in every cell (eq. 10), with either the approach ``δ`` prescribed or the
total force Q = Σ p_I Δx Δy (eq. 13) prescribed (δ then follows). Relation to the paper's eq. 11,
d = ξ_R − ξ_W + u + z_R − z_W: ``h`` is the undeformed separation of the profiles (z_R − z_W in the
paper's notation) and δ = ξ_W − ξ_R the rigid approach of wheel and rail (displacements positive
downwards, package docstring); a coupled time step passes the profile gap and either the approach from the
Green's-function displacements or, when iterating on the force, the force.
Kalker's variational principle: p minimises the complementary energy ½ pᵀAp + pᵀ(h − δ) over p ≥ 0
(force control: with Σ p ΔxΔy = Q, δ being the Lagrange multiplier). A is symmetric positive definite, so
the solution is unique.

Two algorithms solve it to the same discrete solution:

* ``"dense"`` — the reference: Kalker's active-set algorithm (NORM) with dense influence matrices. Solve
  the equality problem on the contact set C (Cholesky of A_CC; for force control the multiplier δ by the
  Schur complement), drop cells with p < 0, add exterior cells with d < 0, repeat. O(|C|³) per iteration.
* ``"subset"`` — the same active-set algorithm for approach control on exactly the cells that can touch.
  With δ prescribed, a cell with h ≥ δ can never carry pressure (d = h − δ + u ≥ u ≥ 0), so the problem
  lives on the candidate set S = {h < δ}: typically a few hundred cells of a potential contact area of
  thousands (two patches far apart, or a long thin overlap, fill their bounding box poorly). A_SS is built
  once (compiled gather), the iteration starts from the cells with h < (δ + min h)/2 (the Hertzian contact
  set: half the overlap area), and each Cholesky of A_CC is compiled. The solution is exact to rounding
  (residual ~1e-12). Auto-selected for approach control when |S| ≤ ``SUBSET_AUTO_MAX_CELLS``; should its
  iteration limit be reached, the solve falls back to the iterative methods.
* ``"fft"`` — matrix-free: a bound-constrained, preconditioned conjugate-gradient iteration in the spirit of
  Polonsky & Keer (Wear 231, 1999) and Vollebregt (J. Comput. Phys. 257, 2014). Products A·t are exact
  non-periodic FFT convolutions (:class:`~sim_core.contact.influence.InfluenceOperator`); the
  preconditioner is the inverse of the SPD periodic circulant of the window (Hertz, 48×48 cells, 812 in
  contact: condition number 1.94 on the force-projected subspace, 22 without it, and the latter grows with
  the grid); force control projects the search directions on Σ p = const; cells are released when p
  would become negative and taken up when their gap is negative (proportioning, as in Dostál's MPRGP).
  Search directions use single precision; the displacement field is kept in double precision and
  recomputed exactly before convergence is accepted. Auto-selected above ``DENSE_AUTO_MAX_CELLS``.

Convergence measure (both algorithms, reported as ``residual``): the natural residual of the
complementarity problem in pressure units, relative to the maximum pressure,

    residual = max_I |min(p_I, d_I / A_II)| / max_I p_I,

i.e. the largest pressure change that would close a gap error on its own cell. The pressure error is of
the same size: on random non-Hertzian and Hertzian problems ‖p − p_exact‖∞ / (residual · max p) ≤ 1.6
(median 1.0). The iteration therefore stops at ``residual ≤ tol / 2``, so that ``tol`` bounds the pressure
error relative to the maximum pressure (``tol = 1e-6``: "converged to 1e-6 p_max").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .._validate import (
    ParameterError,
    check_output_finite,
    finite_array,
    require_choice,
    require_finite,
    require_in_range,
    require_int,
    require_nonnegative,
    require_positive,
)
from . import _kernels as _k
from .influence import STEEL_ON_STEEL, MaterialPair, dense_influence_operator, influence_operator

__all__ = [
    "DENSE_AUTO_MAX_CELLS",
    "DENSE_AUTO_MAX_CELLS_WARM",
    "SUBSET_AUTO_MAX_CELLS",
    "ContactConvergenceError",
    "ContactPatch",
    "NormalContactResult",
    "PotentialArea",
    "potential_contact_area",
    "solve_normal",
]

#: ``method="auto"`` solves windows of at most this many cells with the dense reference (cold start), or
#: ``DENSE_AUTO_MAX_CELLS_WARM`` with a warm start (measured crossovers against "fft", Hertz, one thread).
DENSE_AUTO_MAX_CELLS = 144
DENSE_AUTO_MAX_CELLS_WARM = 324
#: ``method="dense"`` refuses windows larger than this (its matrices grow as cells²).
DENSE_MAX_CELLS = 6400
#: Approach control, ``method="auto"``: when at most this many cells have gap < δ (the only cells that can
#: touch), the problem is solved on exactly those cells by Kalker's active set with a compiled Cholesky
#: ("subset"); crossover against "fft" measured by ``scripts/bench_contact.py`` (see ``_solve_subset``).
SUBSET_AUTO_MAX_CELLS = 600
#: ``method="subset"`` refuses more candidate cells than this.
SUBSET_MAX_CELLS = 4000
#: Force control: estimate of the elastic approach from Q = c E* δ √S(δ) (S = rigid-overlap area). Hertz
#: gives c ∈ [0.532, 1.07] for every ellipse eccentricity and a flat punch 1.13, so c = 0.5 over-estimates δ.
_APPROACH_ESTIMATE_C = 0.5
#: Force control: the window threshold is min(gap) + (1 + _MARGIN) × the estimated elastic approach.
_MARGIN = 0.25


class ContactConvergenceError(RuntimeError):
    """The contact iteration did not converge: ``residual`` (natural residual relative to p_max, module
    docstring) and ``iterations`` reached. No pressure is returned."""

    def __init__(self, message: str, *, residual: float, iterations: int):
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations


@dataclass(frozen=True)
class ContactPatch:
    """One connected contact patch (cells touching at an edge or a corner belong to the same patch).

    ``force`` [N], ``area`` [m²] (cells × ΔxΔy), ``centroid`` (x, y) [m] the pressure-weighted centre in the
    caller's coordinates, ``max_pressure`` [Pa], ``n_cells``, ``rows``/``cols`` its bounding box on the
    caller's grid.
    """

    force: float
    area: float
    centroid: tuple[float, float]
    max_pressure: float
    n_cells: int
    rows: slice
    cols: slice


@dataclass(frozen=True)
class NormalContactResult:
    """Solution of the normal contact problem on the caller's grid.

    ``pressure`` (ny, nx) [Pa] ≥ 0, compressive positive; ``contact`` (ny, nx) bool, cells with p > 0;
    ``force`` Q = Σ p ΔxΔy [N] (eq. 13); ``approach`` δ [m] (deformed gap d = gap − δ + u);
    ``max_pressure`` [Pa]; ``patches``: tuple of :class:`ContactPatch`, ordered by lateral then longitudinal
    centroid; ``iterations`` (active-set iterations for "dense", CG iterations for "fft");
    ``converged`` (always True: a failed solve raises :class:`ContactConvergenceError`); ``residual``: the
    natural residual relative to ``max_pressure`` (module docstring); ``method`` used; ``window``:
    (rows, cols) slices of the grid actually solved (the potential contact area); ``touches_boundary``: True
    if the contact reaches the edge of the caller's grid, so the grid may be too small;
    ``operator_applications``: FFT convolutions used (0 for "dense"). Iterations and operator applications
    add up over window enlargements (force control, when the approach exceeds the first window's estimate).
    ``series_displacement`` [m]: c·Q of a ``series_compliance`` c (zero without one); the total approach of
    the two bodies' far points is ``approach + series_displacement``.
    """

    pressure: np.ndarray
    contact: np.ndarray
    force: float
    approach: float
    max_pressure: float
    patches: tuple
    iterations: int
    converged: bool
    residual: float
    method: str
    window: tuple
    touches_boundary: bool
    dx: float
    dy: float
    operator_applications: int = 0
    series_displacement: float = 0.0

    @property
    def area(self) -> float:
        """Total contact area [m²]."""
        return float(np.count_nonzero(self.contact)) * self.dx * self.dy

    @property
    def n_patches(self) -> int:
        return len(self.patches)


@dataclass(frozen=True)
class PotentialArea:
    """A rectangular window of a gap grid that contains every cell that can come into contact.

    ``rows``, ``cols``: slices into the full grid of shape ``grid_shape``; ``threshold`` [m]: every cell
    whose gap is below it lies inside the window (contact needs gap < approach, since u ≥ 0).
    """

    rows: slice
    cols: slice
    threshold: float
    grid_shape: tuple

    @property
    def shape(self) -> tuple:
        return (self.rows.stop - self.rows.start, self.cols.stop - self.cols.start)

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1]

    def crop(self, field_: np.ndarray) -> np.ndarray:
        """The window's part of a full-grid array."""
        return np.asarray(field_)[self.rows, self.cols]

    def embed(self, sub: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """A full-grid array holding ``sub`` in the window and ``fill`` elsewhere."""
        out = np.full(self.grid_shape, fill, dtype=np.asarray(sub).dtype)
        out[self.rows, self.cols] = sub
        return out


# ----------------------------------------------------------------------------------------------------------
# Validation and potential contact area
# ----------------------------------------------------------------------------------------------------------


def _check_gap(gap) -> np.ndarray:
    g = finite_array("gap [m]", gap, ndim=2)
    if g.shape[0] < 1 or g.shape[1] < 1:
        raise ParameterError(f"gap [m] must have at least one cell, got shape {g.shape}")
    return np.ascontiguousarray(g)


def _check_control(force, approach):
    if (force is None) == (approach is None):
        raise ParameterError(
            f"prescribe exactly one of force [N] (>= 0) and approach [m]; got force={force!r}, approach={approach!r}"
        )
    if force is not None:
        return require_nonnegative("force [N]", force), None
    return None, require_finite("approach [m]", approach)


def _estimate_approach(gap: np.ndarray, dA: float, force: float, estar: float) -> float:
    """Upper estimate of the approach for a force [N]: smallest δ with c E* (δ − min h) √S(δ) ≥ Q.

    S(δ) is the rigid-overlap area (cells with gap < δ). See ``_APPROACH_ESTIMATE_C``.
    """
    hs = np.sort(gap, axis=None)
    h0 = hs[0]
    if force <= 0.0:
        return float(h0)
    k = np.arange(1, hs.size + 1)
    # At level δ = hs[k] (k ≥ 1) the overlap holds the k cells below it.
    lev = hs[1:] - h0
    f = _APPROACH_ESTIMATE_C * estar * lev * np.sqrt(k[:-1] * dA)
    idx = np.flatnonzero(f >= force)
    if idx.size:
        i = int(idx[0])
        # Between the levels hs[i] and hs[i+1] the overlap holds k = i + 1 cells and f is linear in δ.
        return float(max(hs[i], h0 + force / (_APPROACH_ESTIMATE_C * estar * math.sqrt((i + 1) * dA))))
    # Every cell overlaps: extrapolate with the full area.
    return float(h0 + force / (_APPROACH_ESTIMATE_C * estar * math.sqrt(hs.size * dA)))


def _quantised(m: int) -> int:
    """Window sizes are rounded up to multiples of 4 (≤ 32 cells), 8 (≤ 96) or 16 cells, so that a moving,
    changing contact reuses a few memoised FFT operators instead of building one per time step."""
    q = 4 if m <= 32 else (8 if m <= 96 else 16)
    return -(-m // q) * q


def _extend(lo: int, hi: int, n: int) -> tuple[int, int]:
    """Grow the inclusive index range [lo, hi] to the quantised size, centred, kept inside [0, n)."""
    size = min(_quantised(hi - lo + 1), n)
    extra = size - (hi - lo + 1)
    lo -= extra // 2
    hi += extra - extra // 2
    if lo < 0:
        hi, lo = hi - lo, 0
    if hi > n - 1:
        lo, hi = lo - (hi - n + 1), n - 1
    return lo, hi


def _window_for(gap: np.ndarray, threshold: float, pad: int, mask: np.ndarray | None = None) -> PotentialArea:
    ny, nx = gap.shape
    mask = gap < threshold if mask is None else mask
    if not mask.any():
        iy, ix = np.unravel_index(int(np.argmin(gap)), gap.shape)
        r0 = r1 = iy
        c0 = c1 = ix
    else:
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        r0, r1, c0, c1 = rows[0], rows[-1], cols[0], cols[-1]
    r0, c0 = max(0, r0 - pad), max(0, c0 - pad)
    r1, c1 = min(ny - 1, r1 + pad), min(nx - 1, c1 + pad)
    r0, r1 = _extend(int(r0), int(r1), ny)
    c0, c1 = _extend(int(c0), int(c1), nx)
    return PotentialArea(slice(r0, r1 + 1), slice(c0, c1 + 1), float(threshold), (ny, nx))


def potential_contact_area(gap, dx: float, dy: float, *, force=None, approach=None,
                           materials: MaterialPair = STEEL_ON_STEEL, pad: int = 2,
                           margin: float = _MARGIN) -> PotentialArea:
    """Choose the potential contact area from the gap: the bounding box of the cells whose gap is below a
    threshold, padded by ``pad`` cells, rounded up to a multiple of 4, 8 or 16 cells (so that successive time
    steps share memoised FFT operators) and clipped to the grid.

    Approach control: threshold = ``approach`` — exact, as no cell with gap ≥ δ can touch (u ≥ 0).
    Force control: threshold = min(gap) + (1 + ``margin``)·δₑ with δₑ the estimate of the elastic approach
    from Q = c E* δₑ √S (S the rigid-overlap area; c = 0.5 over-estimates δₑ for every Hertzian and
    punch-like contact). :func:`solve_normal` checks afterwards that the computed approach lies below the
    threshold, and enlarges the window if it does not.
    """
    g = _check_gap(gap)
    dx = require_positive("dx [m]", dx)
    dy = require_positive("dy [m]", dy)
    force, approach = _check_control(force, approach)
    pad = require_int("pad [cells]", pad, minimum=0)
    margin = require_nonnegative("margin", margin)
    if not isinstance(materials, MaterialPair):
        raise ParameterError(f"materials must be a MaterialPair, got {materials!r}")
    if approach is not None:
        return _window_for(g, approach, pad)
    return _window_for(g, _force_threshold(g, dx * dy, force, materials.combined_modulus, margin), pad)


def _force_threshold(gap, dA, force, estar, margin=_MARGIN) -> float:
    h0 = float(gap.min())
    return h0 + (1.0 + margin) * (_estimate_approach(gap, dA, force, estar) - h0)


# ----------------------------------------------------------------------------------------------------------
# Residual
# ----------------------------------------------------------------------------------------------------------


def _natural_residual(p: np.ndarray, d: np.ndarray, a00: float) -> float:
    """max |min(p, d/A_00)| / max p  (0 when p ≡ 0 and d ≥ 0)."""
    pmax = float(p.max()) if p.size else 0.0
    r = float(np.max(np.abs(np.minimum(p, d / a00))))
    if pmax <= 0.0:
        return 0.0 if r == 0.0 else math.inf
    return r / pmax


# ----------------------------------------------------------------------------------------------------------
# Dense reference: Kalker's active-set algorithm
# ----------------------------------------------------------------------------------------------------------


def _solve_dense(h, kernel, dA, a00, force, approach, p_init, max_iter, threshold, series=0.0):
    from .influence import _matrix_from_kernel

    ny, nx = h.shape
    n = ny * nx
    hf = h.ravel()
    if p_init is not None and np.any(p_init > 0):
        C = p_init.ravel() > 0
    else:
        C = hf < (approach if approach is not None else threshold)
    if not C.any():
        C[int(np.argmin(hf))] = True
    seen = set()
    delta = approach
    for it in range(1, max_iter + 1):
        key = C.tobytes()
        if key in seen:
            raise ContactConvergenceError(
                f"dense active-set iteration cycles after {it - 1} iterations", residual=math.inf, iterations=it - 1
            )
        seen.add(key)
        idx = np.flatnonzero(C)
        A_C = _matrix_from_kernel(kernel, ny, nx, None, idx)  # (n, |C|)
        if series:
            A_C = A_C + series  # series compliance: a uniform displacement c·dA per unit pressure of any cell
        cho = sla.cho_factor(A_C[idx], lower=True, check_finite=False)
        if force is not None:
            x1 = sla.cho_solve(cho, np.ones(idx.size), check_finite=False)
            x2 = sla.cho_solve(cho, hf[idx], check_finite=False)
            delta = (force / dA + x2.sum()) / x1.sum()
            pc = delta * x1 - x2
        else:
            pc = sla.cho_solve(cho, delta - hf[idx], check_finite=False)
        neg = pc < 0.0
        if neg.any():
            if neg.all():
                if force is not None:
                    # Keep the cell that the equality solution loads most.
                    C[:] = False
                    C[idx[int(np.argmax(pc))]] = True
                    continue
                p = np.zeros(n)
                return p.reshape(ny, nx), delta, it
            C[idx[neg]] = False
            continue
        d = hf - delta + A_C @ pc
        scale = max(float(pc.max()), 0.0) * a00
        add = (~C) & (d < -1e-13 * max(scale, np.finfo(float).tiny))
        if add.any():
            C |= add
            continue
        p = np.zeros(n)
        p[idx] = pc
        return p.reshape(ny, nx), float(delta), it
    raise ContactConvergenceError(
        f"dense active-set iteration did not converge in {max_iter} iterations", residual=math.inf,
        iterations=max_iter,
    )


#: The subset active set's first iterations drop and add cells in one step (``_kernels.active_set``); measured on
#: the reference passage with the last step's contact area as the start: 3.0 → 2.3 iterations per solve.
_SIMULTANEOUS_ITERATIONS = 4


def _solve_subset(h, dx, dy, approach, materials, p_warm, series, origin, max_iter, tol, forced,
                  initial_contact=None):
    """Approach control on the candidate cells S = {h < δ} only (module docstring, "subset").

    Returns the result, or None when ``method="auto"`` should use another method (too many candidates, or
    the active set hit its iteration limit). ``scripts/bench_contact.py`` (subset section): a two-patch
    problem with 116 candidates in a 2500-cell window 0.54 ms vs 2.1 ms for the windowed fft solve; compact
    Hertz contacts break even up to ≈ 700 candidates and are 7× slower at 1100 (hence the 600 limit).
    """
    S = h < approach
    n = int(np.count_nonzero(S))
    limit = SUBSET_MAX_CELLS if forced else SUBSET_AUTO_MAX_CELLS
    if n > limit:
        if forced:
            raise ParameterError(f"method='subset' is limited to {SUBSET_MAX_CELLS} candidate cells (gap < "
                                 f"approach), got {n}; use method='fft'")  # fmt: skip
        return None
    win = _window_for(h, approach, 0, S)  # quantised bounding box: memoised operators are reused
    op = influence_operator(win.shape[0], win.shape[1], dx, dy, materials)
    Sw = win.crop(S)
    ys, xs = np.nonzero(Sw)
    hs = win.crop(h)[Sw]
    A = np.empty((n, n))
    _k.subset_matrix(op.kernel, win.shape[0], win.shape[1], ys.astype(np.int64), xs.astype(np.int64),
                     float(series), A)  # fmt: skip
    rhs = approach - hs
    C = None
    if p_warm is not None:
        C = np.ascontiguousarray(win.crop(p_warm)[Sw] > 0)
    elif initial_contact is not None:
        C = np.ascontiguousarray(win.crop(initial_contact)[Sw])
    if C is None or not C.any():
        C = hs < 0.5 * (approach + float(hs.min()))
    p, iters, status = _k.active_set(A, rhs, C, max_iter if max_iter is not None else 100, _SIMULTANEOUS_ITERATIONS)
    if status < 0:
        if forced:
            raise ContactConvergenceError(f"subset active set did not converge in {iters} iterations",
                                          residual=math.inf, iterations=iters)  # fmt: skip
        return None
    res = _natural_residual(p, A @ p - rhs, op.diagonal)
    if res > max(_RESIDUAL_SAFETY * tol, 1e-10):
        if forced:
            raise ContactConvergenceError(f"subset active set ended with residual {res:.3g} > tol/2",
                                          residual=res, iterations=iters)  # fmt: skip
        return None
    pw = np.zeros(win.shape)
    pw[Sw] = p
    return _result(win.embed(pw), approach, dx, dy, origin, iters, res, "subset", (win.rows, win.cols), 0)


# ----------------------------------------------------------------------------------------------------------
# Matrix-free: bound-constrained preconditioned conjugate gradients with FFT products
# ----------------------------------------------------------------------------------------------------------

#: fft method: windows of at most this many cells use explicit dense matrices for both products (measured
#: crossover on this machine: 2x faster at ~800 cells, slower beyond ~1100 when the matrix leaves the cache).
DENSE_MATVEC_MAX_CELLS = 1024
#: At most this many cells changed by clipping/adding are applied as kernel columns instead of a convolution.
_COLUMN_UPDATE_MAX = 12
#: The iteration stops at residual <= this × tol (error/residual <= 1.6 observed; see the module docstring).
_RESIDUAL_SAFETY = 0.5
#: Exterior cells are taken up when their gap violation exceeds this multiple of the contact-set residual.
_PROPORTIONING = 1.0
#: Recompute u = A p exactly when the residual has fallen by this factor since the last exact u.
_REPLACE_FACTOR = 1e-4


def _initial_pressure(h, dA, force, approach, threshold):
    """Cold start: the Hertzian shape p ∝ √(δ_s − h)₊ with δ_s halfway to the (estimated) approach."""
    h0 = float(h.min())
    level = (approach if approach is not None else threshold)
    ds = h0 + 0.5 * (level - h0)
    s = np.sqrt(np.maximum(ds - h, 0.0))
    if not np.any(s > 0):
        s = np.zeros_like(h)
        s[np.unravel_index(int(np.argmin(h)), h.shape)] = 1.0
    return s


def _solve_cg(h, op, op_dir, dA, force, approach, p0, tol, max_iter, series=0.0):
    """Bound-constrained PCG on one window; returns (p, delta, iterations, residual, n_conv).

    ``op`` (float64) gives the displacements, ``op_dir`` (float64 or float32) the search-direction products
    and the preconditioner. The displacement u = A p is updated by the exact recurrence u ← u − τ A t (plus
    kernel columns for the few cells clipped to zero) and recomputed with ``op`` before convergence is
    accepted, so the reported residual is that of the returned pressure.

    Iteration (one product A t and one preconditioner application per step):
      1. d = h + u − δ (δ = mean over the contact set for force control); natural residual; stop if ≤ tol.
      2. Free set F = contact set, plus the exterior cells with d < 0 if their violation exceeds the
         residual on the contact set (proportioning; CG restarts then).
      3. z = M r on F (r = d on F), projected on Σ = 0 for force control; t = z + β t (Fletcher–Reeves).
      4. τ = r·t / t·A t; p ← max(p − τ t, 0); u ← u − τ A t (+ columns of A for the clipped cells);
         force control rescales p (and u) to the prescribed force after clipping.
    """
    a00 = op.diagonal
    ny, nx = h.shape
    n = ny * nx
    force_ctrl = force is not None
    if series and not force_ctrl:
        # Series compliance (approach control only): the operator is A' = A + c 1 1ᵀ (c = compliance × dA),
        # still symmetric positive definite; u tracks A' p.
        base = op

        class _Shifted:
            diagonal = base.diagonal
            kernel = base.kernel

            @staticmethod
            def apply(x):
                return base.apply(x) + series * float(x.sum())

        op = _Shifted()
    else:
        series = 0.0
    hf = np.ascontiguousarray(h, dtype=float).ravel()
    p = np.array(p0, dtype=float).reshape(ny, nx)
    nconv = 0
    if force_ctrl:
        p *= force / (dA * p.sum())
    u = op.apply(p)
    nconv += 1
    if not force_ctrl:
        # Best multiple of the start along its own direction (free: u is linear in p).
        pu = float(np.vdot(p, u))
        kappa = -float(np.vdot(p, h - approach)) / pu if pu > 0 else 0.0
        if kappa > 0.0:
            p *= kappa
            u *= kappa
        else:
            p = np.where(h < approach, (approach - h) / a00, 0.0)
            u = op.apply(p)
            nconv += 1
    pf = p.ravel()
    uf = u.ravel()
    d = np.empty(n)
    r2 = np.empty((ny, nx))
    rf = r2.ravel()
    free = np.empty(n, dtype=np.bool_)
    t = np.zeros(n)
    t2 = t.reshape(ny, nx)
    neg_idx = np.empty(n, dtype=np.int64)
    neg_dp = np.empty(n)
    kernel = op.kernel
    appr = 0.0 if force_ctrl else float(approach)
    rz_old = 0.0
    restart = True
    u_exact = True
    res = res_exact = math.inf
    delta = appr
    for it in range(max_iter + 1):
        delta, pmax, rmax, ncon, nfree, expand = _k.gap_state(hf, uf, pf, force_ctrl, appr, a00, _PROPORTIONING,
                                                              d, rf, free)
        if ncon > 0:
            res = rmax / pmax
        else:
            res = 0.0 if nfree == 0 else math.inf
        if u_exact:
            res_exact = res
        if res <= tol or (not u_exact and res > 10.0 * tol and res <= _REPLACE_FACTOR * res_exact):
            # Accept only with an exactly recomputed u; also replace the recurred u once the residual has
            # fallen by _REPLACE_FACTOR (bounds the drift of single-precision directions, which is ~1e-7 of
            # the pressure change since the last exact u, so CG need not restart).
            if u_exact:
                return p, delta, it, res, nconv
            u = op.apply(p)
            uf = u.ravel()
            nconv += 1
            u_exact = True
            continue
        if it == max_iter:
            break
        if ncon == 0:
            # Approach control, every cell released: restart from the rigid overlap.
            p[...] = np.where(d.reshape(ny, nx) < 0, -d.reshape(ny, nx) / a00, 0.0)
            u = op.apply(p)
            uf = u.ravel()
            nconv += 1
            u_exact = True
            restart = True
            continue
        z = op_dir.precondition(r2)
        nconv += 1
        rz = _k.direction(z.ravel(), rf, t, free, nfree, force_ctrl, rz_old, restart or expand)
        rz_old = rz
        restart = expand
        q = op_dir.apply(t2)
        if series:
            q = q + series * float(t.sum())
        nconv += 1
        tau, tq, k, psum = _k.step(pf, uf, t, q.ravel(), rf, neg_idx, neg_dp)
        if not tq > 0.0:
            raise ContactConvergenceError(
                f"contact CG broke down (non-positive curvature {tq:.3g} along the search direction) at "
                f"iteration {it}: residual {res:.3g}", residual=res, iterations=it)
        u_exact = False
        if k:
            s = force / (dA * psum) if force_ctrl else 1.0
            if k <= _COLUMN_UPDATE_MAX:
                _k.add_columns(uf, kernel, ny, nx, neg_idx, neg_dp, k)
                if series:
                    uf += series * float(neg_dp[:k].sum())
                if s != 1.0:
                    pf *= s
                    uf *= s
            else:
                if s != 1.0:
                    pf *= s
                u = op.apply(p)
                uf = u.ravel()
                nconv += 1
                u_exact = True
    raise ContactConvergenceError(
        f"contact CG did not converge in {max_iter} iterations: residual {res:.3g} (relative to p_max) > tol "
        f"{tol:.3g}", residual=res, iterations=max_iter,
    )


# ----------------------------------------------------------------------------------------------------------
# Public entry point
# ----------------------------------------------------------------------------------------------------------


def _pin_available(p_warm, win) -> bool:
    return p_warm is not None and bool(np.any(win.crop(p_warm) > 0))


def _patches(pressure, dx, dy, origin):
    """The connected patches (8-connectivity) of the contact, by one compiled pass over the grid."""
    stats = _k.patch_statistics(np.ascontiguousarray(pressure, dtype=float))
    out = []
    for tot, scol, srow, cells, pmax, r0, r1, c0, c1 in stats:
        out.append(ContactPatch(force=float(tot) * dx * dy, area=float(cells) * dx * dy,
                                centroid=(origin[0] + dx * float(scol / tot), origin[1] + dy * float(srow / tot)),
                                max_pressure=float(pmax), n_cells=int(cells), rows=slice(int(r0), int(r1)),
                                cols=slice(int(c0), int(c1))))  # fmt: skip
    out.sort(key=lambda c: (c.centroid[1], c.centroid[0]))
    return tuple(out)


def _result(pressure, approach, dx, dy, origin, iterations, residual, method, window, nconv):
    pressure = check_output_finite("contact pressure", pressure)
    pressure.setflags(write=False)
    contact = pressure > 0
    contact.setflags(write=False)
    ny, nx = pressure.shape
    touches = bool(contact[0, :].any() or contact[-1, :].any() or contact[:, 0].any() or contact[:, -1].any())
    force = float(pressure.sum()) * dx * dy
    return NormalContactResult(
        pressure=pressure, contact=contact, force=force, approach=float(approach),
        max_pressure=float(pressure.max()), patches=_patches(pressure, dx, dy, origin), iterations=int(iterations),
        converged=True, residual=float(residual), method=method, window=window, touches_boundary=touches, dx=dx,
        dy=dy, operator_applications=int(nconv),
    )


def solve_normal(gap, dx: float, dy: float, *, force=None, approach=None,
                 materials: MaterialPair = STEEL_ON_STEEL, warm_start=None, tol: float = 1e-6,
                 max_iter: int | None = None, method: str = "auto", potential_area: str = "auto",
                 origin=(0.0, 0.0), pad: int = 2, single_precision_directions: bool = True,
                 series_compliance: float = 0.0, initial_contact=None) -> NormalContactResult:
    """Solve the normal contact problem (eqs. 10–13) for an arbitrary undeformed gap.

    Parameters
    ----------
    gap : (ny, nx) array [m]
        Undeformed separation at the cell centres (may be negative: rigid interpenetration). Row ``iy``
        is at y = origin[1] + iy·dy, column ``ix`` at x = origin[0] + ix·dx. Several separated low regions
        give several patches in one solve, with their elastic interaction.
    dx, dy : float [m]
        Cell sizes along x (columns) and y (rows); they may differ.
    force : float [N], optional
        Prescribed total force Q ≥ 0 (compression). Q = 0 gives zero pressure and the approach min(gap).
    approach : float [m], optional
        Prescribed rigid approach δ (deformed gap d = gap − δ + u). If gap ≥ δ everywhere there is no
        contact: zero force, not an error. Exactly one of ``force`` and ``approach``.
    materials : MaterialPair
        Default steel on steel (E = 210 GPa, ν = 0.3). Only E* enters (see ``influence`` for β ≠ 0).
    warm_start : NormalContactResult or (ny, nx) array [Pa], optional
        Previous solution (e.g. the last time step) to start from; its contact set and pressure shape are
        used (for force control it is rescaled to the new force).
    tol : float
        Target accuracy of the pressure relative to its maximum, 1e-10 … 1e-2 (rounding limits the residual
        to ~1e-12); the iteration stops at a natural residual ≤ tol/2 (module docstring).
    max_iter : int, optional
        Iteration limit (default 200 for "dense", 50 + 4 √cells for "fft"); exceeding it raises
        :class:`ContactConvergenceError` with the residual reached.
    method : "auto" | "dense" | "subset" | "fft"
        "auto": approach control with at most ``SUBSET_AUTO_MAX_CELLS`` candidate cells (gap < δ): subset;
        otherwise dense for windows of at most ``DENSE_AUTO_MAX_CELLS`` cells (``DENSE_AUTO_MAX_CELLS_WARM``
        with a warm start), else fft. "subset" needs approach control (module docstring).
    potential_area : "auto" | "full"
        "auto": solve only on the window of cells that can touch (:func:`potential_contact_area`; the
        result is verified to be the solution on the full grid and the window enlarged if not). "full":
        the whole grid is the potential contact area.
    origin : (x0, y0) [m]
        Coordinates of the centre of cell (0, 0), for the patch centroids.
    pad : int
        Cells added around the automatic window.
    single_precision_directions : bool
        fft method: compute CG search directions with float32 FFTs (the residual stays float64).
    series_compliance : float [m/N]
        A linear compliance c in series with the contact (e.g. the quasi-static residual flexibility of a
        truncated modal track model): the deformed gap becomes d = gap − δ + c·Q + u. With approach control
        the prescribed ``approach`` is the total δ = δ_contact + c·Q and is solved exactly (the influence
        operator becomes A + c·ΔxΔy·11ᵀ); with force control it only adds c·Q to the approach. The result's
        ``approach`` is δ_contact and ``series_displacement`` is c·Q.
    initial_contact : (ny, nx) bool array, optional
        A guess of the contact area for the subset method's active set (e.g. the previous time step's
        contact area carried along with the wheel). It changes only how many active-set iterations are
        needed — the subset solution is exact whatever the start — and is ignored by the other methods, so
        a result never depends on it beyond rounding. (``warm_start``, if given, takes precedence.)

    Returns
    -------
    NormalContactResult
        Pressure [Pa] and contact mask on the full grid, force [N], approach [m], patches, diagnostics.
    """
    h = _check_gap(gap)
    dx = require_positive("dx [m]", dx)
    dy = require_positive("dy [m]", dy)
    force, approach = _check_control(force, approach)
    if not isinstance(materials, MaterialPair):
        raise ParameterError(f"materials must be a MaterialPair, got {materials!r}")
    tol = require_in_range("tol", tol, 1e-10, 1e-2)
    method = require_choice("method", method, ("auto", "dense", "subset", "fft"))
    potential_area = require_choice("potential_area", potential_area, ("auto", "full"))
    pad = require_int("pad [cells]", pad, minimum=0)
    if max_iter is not None:
        max_iter = require_int("max_iter", max_iter, minimum=1)
    try:
        origin = (float(origin[0]), float(origin[1]))
    except (TypeError, IndexError, ValueError):
        raise ParameterError(f"origin must be a pair (x0, y0) [m], got {origin!r}") from None
    if not all(math.isfinite(v) for v in origin):
        raise ParameterError(f"origin must be finite, got {origin!r}")
    series_compliance = require_nonnegative("series_compliance [m/N]", series_compliance)
    if initial_contact is not None:
        initial_contact = np.asarray(initial_contact, dtype=bool)
        if initial_contact.shape != h.shape:
            raise ParameterError(f"initial_contact must have the gap's shape {h.shape}, got {initial_contact.shape}")
    dA = dx * dy
    if series_compliance > 0.0:
        res = _solve_normal(h, dx, dy, force, approach, materials, p_warm_src=warm_start, tol=tol, max_iter=max_iter,
                            method=method, potential_area=potential_area, origin=origin, pad=pad,
                            single_precision_directions=single_precision_directions,
                            series=series_compliance * dA, initial_contact=initial_contact)  # fmt: skip
        shift = series_compliance * res.force
        delta_c = res.approach - shift if approach is not None else res.approach
        return dataclasses.replace(res, approach=float(delta_c), series_displacement=float(shift))
    return _solve_normal(h, dx, dy, force, approach, materials, p_warm_src=warm_start, tol=tol, max_iter=max_iter,
                         method=method, potential_area=potential_area, origin=origin, pad=pad,
                         single_precision_directions=single_precision_directions, series=0.0,
                         initial_contact=initial_contact)


def _solve_normal(h, dx, dy, force, approach, materials, *, p_warm_src, tol, max_iter, method, potential_area,
                  origin, pad, single_precision_directions, series, initial_contact=None) -> NormalContactResult:
    ny, nx = h.shape
    dA = dx * dy
    estar = materials.combined_modulus
    warm_start = p_warm_src
    if force is not None:
        series = 0.0  # with the force prescribed a series compliance only shifts the approach

    p_warm = None
    if warm_start is not None:
        pw = warm_start.pressure if isinstance(warm_start, NormalContactResult) else warm_start
        pw = finite_array("warm_start pressure [Pa]", pw, ndim=2)
        if pw.shape != h.shape:
            raise ParameterError(f"warm_start pressure must have the gap's shape {h.shape}, got {pw.shape}")
        if np.any(pw < 0):
            raise ParameterError("warm_start pressure [Pa] must be >= 0 everywhere")
        p_warm = pw if np.any(pw > 0) else None

    full = (slice(0, ny), slice(0, nx))
    h0 = float(h.min())
    # Trivial cases: no contact.
    if approach is not None and not np.any(h < approach):
        return _result(np.zeros_like(h), approach, dx, dy, origin, 0, 0.0, "none", full, 0)
    if force is not None and force == 0.0:
        return _result(np.zeros_like(h), h0, dx, dy, origin, 0, 0.0, "none", full, 0)

    if method == "subset" and approach is None:
        raise ParameterError("method='subset' needs approach control (give approach=, not force=)")
    if approach is not None and method in ("auto", "subset") and potential_area == "auto":
        out = _solve_subset(h, dx, dy, approach, materials, p_warm, series, origin, max_iter, tol,
                            forced=method == "subset", initial_contact=initial_contact)  # fmt: skip
        if out is not None:
            return out

    threshold = approach if approach is not None else _force_threshold(h, dA, force, estar)

    total_iters = total_conv = 0
    for _attempt in range(8):
        if potential_area == "auto":
            win = _window_for(h, threshold, pad)
        else:
            win = PotentialArea(full[0], full[1], math.inf, h.shape)
        hw = win.crop(h)
        m = hw.size
        meth = method
        if meth == "auto":
            limit = DENSE_AUTO_MAX_CELLS_WARM if _pin_available(p_warm, win) else DENSE_AUTO_MAX_CELLS
            meth = "dense" if m <= limit else "fft"
        if meth == "dense" and m > DENSE_MAX_CELLS:
            raise ParameterError(
                f"method='dense' is limited to {DENSE_MAX_CELLS} cells in the potential contact area, got {m} "
                f"({hw.shape[0]}x{hw.shape[1]}); use method='fft'"
            )
        pin = win.crop(p_warm) if p_warm is not None else None
        if pin is not None and not np.any(pin > 0):
            pin = None
        op = influence_operator(hw.shape[0], hw.shape[1], dx, dy, materials)
        if meth == "dense":
            it_max = max_iter if max_iter is not None else 200
            pw_, delta, iters = _solve_dense(hw, op.kernel, dA, op.diagonal, force, approach, pin, it_max, threshold,
                                             series)  # fmt: skip
            u = op.apply(pw_) + series * float(pw_.sum())
            d = hw - delta + u
            res = _natural_residual(pw_, d, op.diagonal) if pw_.max() > 0 else 0.0
            nconv = 0
            if res > max(_RESIDUAL_SAFETY * tol, 1e-10):
                raise ContactConvergenceError(
                    f"dense active set ended with residual {res:.3g} > tol/2 = {_RESIDUAL_SAFETY * tol:.3g}",
                    residual=res, iterations=iters)
        else:
            it_max = max_iter if max_iter is not None else int(50 + 4 * math.sqrt(m))
            if pin is None:
                pin = _initial_pressure(hw, dA, force, approach, threshold)
            if m <= DENSE_MATVEC_MAX_CELLS:
                # small windows: explicit matrices (BLAS gemv) beat four FFT calls of fixed overhead
                op = op_dir = dense_influence_operator(hw.shape[0], hw.shape[1], dx, dy, materials)
            else:
                op_dir = influence_operator(hw.shape[0], hw.shape[1], dx, dy, materials, np.float32) \
                    if single_precision_directions else op
            try:
                pw_, delta, iters, res, nconv = _solve_cg(hw, op, op_dir, dA, force, approach, pin,
                                                          _RESIDUAL_SAFETY * tol, it_max, series)
            except ContactConvergenceError as err:
                raise ContactConvergenceError(
                    f"{err} (window {hw.shape[0]}x{hw.shape[1]} cells, {'force' if force is not None else 'approach'}"
                    " control)", residual=err.residual, iterations=err.iterations) from None
        total_iters += iters
        total_conv += nconv
        covers_grid = win.shape == h.shape
        if covers_grid or delta < threshold or force is None:
            # Every cell outside the window has gap >= threshold > δ, so it cannot touch (u >= 0): the window
            # solution is the solution on the whole grid.
            p_full = win.embed(pw_)
            return _result(p_full, delta, dx, dy, origin, total_iters, res, meth, (win.rows, win.cols), total_conv)
        # The approach exceeds the window's threshold: cells outside may touch. Enlarge and re-solve.
        threshold = h0 + 1.5 * (delta - h0)
        p_warm = win.embed(pw_)
    raise ContactConvergenceError("potential contact area did not settle in 8 enlargements", residual=math.inf,
                                  iterations=0)
