"""The complex-mode eigen-solver (direct LAPACK steps + compiled Schur eigenvectors) against scipy's ``eig``."""

import numpy as np
import pytest
import scipy.linalg as sla

from sim_core.track._lapack import eig_top_rows


def _upper_half(w: np.ndarray) -> np.ndarray:
    return np.sort_complex(w[w.imag >= 0.0])


def _residual(S: np.ndarray, w: np.ndarray, X: np.ndarray) -> float:
    """max_j ‖S x_j − w_j x_j‖ / (‖S‖ ‖x_j‖) (needs all rows of X)."""
    r = S @ X - X * w
    scale = max(np.linalg.norm(S, 2), 1.0)
    return float((np.linalg.norm(r, axis=0) / (scale * np.linalg.norm(X, axis=0))).max())


def _damped_state_matrix(rng, N: int) -> np.ndarray:
    """S = [[0, Ω], [−Ω, −C]] of a random non-proportionally damped system (the complex-mode stage's matrix)."""
    omega = np.sort(rng.uniform(10.0, 1000.0, N))
    G = rng.standard_normal((N, N))
    C = G @ G.T * (40.0 / N) + np.diag(rng.uniform(0.0, 50.0, N))
    S = np.zeros((2 * N, 2 * N))
    S[:N, N:] = np.diag(omega)
    S[N:, :N] = -np.diag(omega)
    S[N:, N:] = -C
    return S


@pytest.mark.parametrize("n", [1, 2, 3, 7, 60, 201])
def test_random_matrices_match_scipy_eig(n):
    rng = np.random.default_rng(n)
    S = rng.standard_normal((n, n))
    w, X = eig_top_rows(S, n)
    w_ref = sla.eigvals(S)
    # one eigenvalue per conjugate pair plus the real ones, each exactly once
    assert w.size == np.count_nonzero(w_ref.imag >= 0.0)
    assert np.all(w.imag >= 0.0)
    assert np.allclose(np.sort_complex(w), _upper_half(w_ref), atol=1e-12 * np.abs(w_ref).max())
    assert _residual(S, w, X) < 1e-13


def test_top_rows_are_the_leading_rows_of_the_full_eigenvectors():
    S = _damped_state_matrix(np.random.default_rng(3), 120)
    n = S.shape[0]
    w_full, X_full = eig_top_rows(S, n)
    w, X = eig_top_rows(S, n // 2)
    assert np.array_equal(w, w_full)
    assert np.allclose(X, X_full[: n // 2], rtol=0, atol=1e-12 * np.abs(X_full).max())


def test_damped_state_matrix_eigenvectors_equal_scipy_up_to_scale():
    S = _damped_state_matrix(np.random.default_rng(7), 150)
    N = S.shape[0] // 2
    w, X = eig_top_rows(S, N)
    w_ref, X_ref = sla.eig(S)
    for j in range(0, w.size, 7):
        k = int(np.argmin(np.abs(w_ref - w[j])))
        assert abs(w_ref[k] - w[j]) < 1e-12 * abs(w[j])
        a, b = X[:, j], X_ref[:N, k]
        c = np.vdot(b, a) / np.vdot(b, b)  # the complex scale between the two
        assert np.linalg.norm(a - c * b) < 1e-10 * np.linalg.norm(a)
    assert np.all(np.isfinite(X))


@pytest.mark.parametrize(
    "S",
    [
        np.zeros((5, 5)),  # every eigenvalue 0: pivots perturbed, no division by zero
        np.eye(4) * 3.0,  # repeated eigenvalue
        np.array([[2.0, 1.0], [0.0, 2.0]]),  # defective (Jordan block)
        np.diag([1.0, 1.0, 2.0, 2.0]) + np.diag([0.0, 0.0, 0.0], 1),
        np.array([[0.0, 1.0], [-1.0, 0.0]]),  # a single conjugate pair ±i
    ],
)
def test_degenerate_and_extreme_matrices_give_finite_eigenpairs(S):
    n = S.shape[0]
    w, X = eig_top_rows(S, n)
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(X))
    assert np.all(np.linalg.norm(X, axis=0) > 0)
    assert np.allclose(np.sort_complex(w), _upper_half(sla.eigvals(S)), atol=1e-10 * max(1.0, np.abs(S).max()))
    assert _residual(S, w, X) < 1e-12


def test_extreme_scale():
    # a ± i with a = 1e150 (scipy's balanced eig returns 1.5e138 here; the unbalanced iteration is exact)
    w, X = eig_top_rows(np.array([[1e150, 1.0], [-1.0, 1e150]]), 2)
    assert w[0] == pytest.approx(1e150 + 1j, rel=1e-15)
    assert np.all(np.isfinite(X))


def test_clustered_eigenvalues_do_not_overflow():
    # upper triangular with nearly equal diagonal and unit coupling: back-substitution grows like (1/δ)^k, the
    # overflow guard rescales instead of returning inf/NaN
    n = 80
    T = np.triu(np.ones((n, n)), 1) + np.diag(1.0 + 1e-13 * np.arange(n))
    w, X = eig_top_rows(T, n)
    assert np.all(np.isfinite(X))
    assert np.all(np.abs(X).max(axis=0) <= 1.0 + 1e-12)  # normalised: largest component of magnitude ~1
    assert np.all(np.linalg.norm(X, axis=0) > 0)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="square"):
        eig_top_rows(np.zeros((3, 4)), 2)
    with pytest.raises(ValueError, match="n_rows"):
        eig_top_rows(np.zeros((3, 3)), 4)
    with pytest.raises(ValueError, match="NaN"):
        eig_top_rows(np.full((3, 3), np.nan), 2)


@pytest.mark.parametrize("n, log_coupling, constant", [(200, 3, True), (250, 10, False), (150, 20, False),
                                                     (64, 20, False)])  # fmt: skip
def test_strongly_non_normal_schur_forms_do_not_overflow(n, log_coupling, constant):
    # Upper (quasi-)triangular with large random couplings: the back-substitution grows by ~|T_ij| / |T_jj − λ|
    # per row even where no pivot is small. Guarding only the divisions let the vector and its right-hand side
    # overflow (RuntimeError "overflowed", or ZeroDivisionError from the compiled kernel, where scipy's eig
    # succeeds); dtrevc also keeps each update |x_j| · ‖T[:j, j]‖₁ bounded.
    rng = np.random.default_rng(n + log_coupling)
    coupling = np.ones((n, n)) if constant else rng.standard_normal((n, n))
    T = np.triu(coupling * 10.0**log_coupling, 1) + np.diag(rng.standard_normal(n))
    for S in (T, _with_random_pairs(rng, T)):
        w, X = eig_top_rows(S, n)
        assert np.all(np.isfinite(w)) and np.all(np.isfinite(X))
        assert np.all(np.linalg.norm(X, axis=0) > 0.7)  # normalised (Schur coordinates: max |re| + |im| = 1)
        assert _residual(S, w, X) < 1e-13
        w3, X3 = eig_top_rows(S, n // 3)
        assert np.array_equal(w3, w) and np.allclose(X3, X[: n // 3], rtol=0, atol=1e-13)


def _with_random_pairs(rng, T):
    """T with some diagonal 1 × 1 blocks merged into 2 × 2 blocks of complex pairs (standard form)."""
    T = T.copy()
    i = 0
    while i < T.shape[0] - 1:
        if rng.random() < 0.5:
            T[i, i + 1], T[i + 1, i], T[i + 1, i + 1] = rng.uniform(0.5, 2), -rng.uniform(0.5, 2), T[i, i]
            i += 2
        else:
            i += 1
    return T


@pytest.mark.parametrize("exponent", [-305, -295, -250, -150, 150, 300, 307])
def test_matrices_near_underflow_or_overflow_are_scaled_as_dgeev_does(exponent):
    # Without dgeev's scaling, entries of 1e-295 gave eigenvalues 20 % off (no error: the QR iteration's
    # negligibility tests are absolute near underflow), and 1e307 did not converge.
    rng = np.random.default_rng(abs(exponent))
    for n in (2, 5, 30, 90):
        A = rng.standard_normal((n, n))
        w_ref, X_ref = eig_top_rows(A, n)
        w, X = eig_top_rows(A * 10.0**exponent, n)
        assert w.shape == w_ref.shape
        assert _greedy_match_distance(w / 10.0**exponent, w_ref) < 1e-13 * np.abs(w_ref).max()
        assert _residual(A, w / 10.0**exponent, X) < 1e-13


def _random_test_matrix(rng, n: int, kind: int) -> np.ndarray:
    """Random real matrices of the structures that stress the Schur steps (deflation, pairs, clusters)."""
    A = rng.standard_normal((n, n))
    if kind == 0:
        return A
    if kind == 1:  # nearly symmetric: mostly real eigenvalues, some close pairs
        return A + A.T + 0.01 * (A - A.T)
    if kind == 2:  # upper triangular: dlaqr0 deflates at once
        return np.triu(A)
    if kind == 3:  # block diagonal 1 × 1 / 2 × 2 (already a real Schur form up to standardisation)
        return _with_random_pairs(rng, np.diag(rng.standard_normal(n)))
    if kind == 4:  # zero rows and columns (zero eigenvalues, exact deflations)
        A[rng.choice(n, max(1, n // 4), replace=False), :] = 0.0
        A[:, rng.choice(n, max(1, n // 5), replace=False)] = 0.0
        return A
    if kind == 5:  # repeated eigenvalues, real and complex, in a random orthogonal basis
        Q = np.linalg.qr(A)[0]
        B = _with_random_pairs(rng, np.diag(rng.choice([1.0, -2.0], n)))
        return Q @ B @ Q.T
    if kind == 6:  # small integers: exact ties and zeros
        return rng.integers(-2, 3, (n, n)).astype(float)
    return np.triu(A, 1) + np.diag(np.full(n, 0.5))  # kind 7: one eigenvalue of multiplicity n, defective


def test_randomized_structures_and_sizes_against_scipy():
    rng = np.random.default_rng(2024)
    for n in [*range(1, 19), 31, 47, 76, 97]:
        for kind in range(8):
            S = _random_test_matrix(rng, n, kind)
            w, X = eig_top_rows(S, n)
            assert np.all(np.isfinite(w)) and np.all(np.isfinite(X)) and np.all(w.imag >= 0.0)
            assert np.all(np.linalg.norm(X, axis=0) > 0.7)  # ‖x‖ = ‖y‖ ≥ 1/√2 (y normalised as dtrevc)
            assert _residual(S, w, X) < 1e-13, (n, kind)
            # the spectrum with the conjugates equals scipy's as a multiset (greedy nearest matching), to within
            # the eigenvalues' conditioning: multiple and defective ones (kinds 4-7) move by ~sqrt(eps) or more
            full = np.concatenate([w, np.conj(w[w.imag > 0])])
            ref = sla.eigvals(S)
            assert full.size == ref.size == n
            tol = (1e-10 if kind < 4 else 1e-4) * max(1.0, np.abs(ref).max())
            assert _greedy_match_distance(full, ref) < tol, (n, kind)
            for k in {1, max(1, n // 2), n - 1} - {0}:
                wk, Xk = eig_top_rows(S, k)
                assert np.array_equal(wk, w)
                assert np.allclose(Xk, X[:k], rtol=0, atol=1e-13)


def _greedy_match_distance(a: np.ndarray, b: np.ndarray) -> float:
    used = np.zeros(b.size, dtype=bool)
    worst = 0.0
    for x in a[np.argsort(-np.abs(a))]:
        d = np.where(used, np.inf, np.abs(b - x))
        k = int(np.argmin(d))
        used[k] = True
        worst = max(worst, float(d[k]))
    return worst


def test_a_failed_qr_iteration_falls_back_to_scipy(monkeypatch):
    import sim_core.track._lapack as L
    from sim_core.track.modal import complex_modes

    real = L._dlaqr0()

    def failing():
        def call(*args):
            real(*args)
            args[-1]._obj.value = 1  # info > 0: "did not converge"

        return call

    S = _damped_state_matrix(np.random.default_rng(11), 40)
    w_ref, X_ref = L.eig_top_rows_reference(S, 40)
    monkeypatch.setattr(L, "_dlaqr0", failing)
    w, X = L.eig_top_rows(S, 40)  # input kept: the scipy result
    assert np.array_equal(w, w_ref) and np.array_equal(X, X_ref)
    with pytest.raises(RuntimeError, match="did not converge"):
        L.eig_top_rows(np.asfortranarray(S.copy()), 40, overwrite_a=True)
    # complex_modes rebuilds its matrix and uses the fallback
    omega = np.linspace(10.0, 400.0, 12)
    C = np.diag(np.full(12, 3.0)) + 0.5
    monkeypatch.undo()
    ref = complex_modes(omega, C)
    monkeypatch.setattr(L, "_dlaqr0", failing)
    import sim_core.track.modal as modal_mod

    monkeypatch.setattr(modal_mod, "eig_top_rows", L.eig_top_rows)
    cm = complex_modes(omega, C)
    assert np.allclose(cm.s, ref.s, rtol=1e-12)
    def residues(c):  # ψ_n ψ_nᵀ / a_n: independent of the eigenvector scaling
        return np.einsum("in,jn->nij", c.psi, c.psi) / c.a[:, None, None]

    assert np.allclose(residues(cm), residues(ref), rtol=1e-9, atol=1e-12 * np.abs(residues(ref)).max())
