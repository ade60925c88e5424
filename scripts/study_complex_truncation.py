"""Study (negative result): truncating the complex-mode treatment to the modes below complex_factor × max_frequency.

    python scripts/study_complex_truncation.py 500 1.2,1.3,1.5,1.75 diag,block,ext,ext2

For the default panel (nominal, and the transition zone at 60 and 480 kN/mm by pad re-analysis), the reduced
model's modes above complex_factor × max_frequency are taken out of the dense 2N' state-space eigenproblem and
treated as (diag) decoupled oscillators with their own modal damping c_ii; (block) one separate complex
eigenproblem for the upper block; (ext) the upper block plus the first-order extension of each eigenvector into
the other block (exact partial fractions of the first-order coupling term); (ext2) ext plus the second-order
eigenvalue shift and a consistent normalisation. Errors are against the full complex treatment of the same
reduced model: point receptance magnitude / phase at 37.2, 47.2, 50.2 m and cross receptances over
0–max_frequency, Green's-function peak and shape (100 km/h, 7 excitation positions), static compliance.
Result (Dec 2026): no factor ≤ 1.75 reaches 0.2 % in both receptance and Green's-function peak; the damping
coupling between the groups is not perturbative (480 kN/mm: 1.7 % receptance / 0.4 % GF peak at 1.75).
"""
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sim_core.track import CrossingPanel, ModalSettings
from sim_core.track import response as R
from sim_core.track.modal import ComplexModes, complex_modes
from sim_core.track.modal_data import ModalData


def resolvent_apply(cm, s, G):
    """Q(s_n)^-1 G[:, n] for each column n, via the modal expansion of cm (block's own modes)."""
    pair = cm.weight == 2
    P1 = cm.psi.T @ G                      # (m, n)
    P2 = np.conj(cm.psi).T @ G
    D1 = cm.a[:, None] * (s[None, :] - cm.s[:, None])
    D2 = np.conj(cm.a)[:, None] * (s[None, :] - np.conj(cm.s)[:, None])
    X = cm.psi @ (P1 / D1) + np.conj(cm.psi[:, pair]) @ (P2[pair] / D2[pair])
    return X

def variant(omega, C, nc, kind):
    N = omega.size
    L, H = slice(0, nc), slice(nc, N)
    cmL = complex_modes(omega[L], C[L, L])
    if kind == "diag":
        w, c = omega[H], np.diag(C)[H]
        s = -c/2 + 1j*np.sqrt(w**2 - c**2/4)
        cmH = ComplexModes(s, np.eye(N - nc, dtype=complex), c + 2*s, np.full(s.size, 2.0))
    else:
        cmH = complex_modes(omega[H], C[H, H])
    psiL = np.zeros((N, cmL.s.size), complex); psiL[L] = cmL.psi
    psiH = np.zeros((N, cmH.s.size), complex); psiH[H] = cmH.psi
    sL, sH = cmL.s.copy(), cmH.s.copy()
    if kind in ("ext", "ext2", "ext2it"):
        CHL = C[H, L]
        eH = -sL * resolvent_apply(cmH, sL, CHL @ cmL.psi)      # H part of L modes
        eL = -sH * resolvent_apply(cmL, sH, CHL.T @ cmH.psi)    # L part of H modes
        psiL[H] = eH; psiH[L] = eL
        if kind in ("ext2", "ext2it"):
            aL0, aH0 = cmL.a, cmH.a
            dsL = -sL * np.einsum("in,in->n", cmL.psi, CHL.T @ eH) / aL0
            dsH = -sH * np.einsum("in,in->n", cmH.psi, CHL @ eL) / aH0
            sL, sH = sL + dsL, sH + dsH
            if kind == "ext2it":
                eH = -sL * resolvent_apply(cmH, sL, CHL @ cmL.psi)
                eL = -sH * resolvent_apply(cmL, sH, CHL.T @ cmH.psi)
                psiL[H] = eH; psiH[L] = eL
    s = np.concatenate([sL, sH]); psi = np.concatenate([psiL, psiH], axis=1)
    wt = np.concatenate([cmL.weight, cmH.weight])
    if kind in ("ext2", "ext2it"):
        a = np.einsum("in,in->n", psi, C @ psi) + 2 * s * np.einsum("in,in->n", psi, psi)
    else:
        a = np.concatenate([cmL.a, cmH.a])
    return ComplexModes(s, psi, a, wt)

def md_of(p, red, cm):
    Rr = red.Kinv_rail - (red.V_rail / red.omega**2) @ red.V_rail.T
    sh = red.V_rail @ cm.psi
    return ModalData(p.fe.running.x, sh[0::2], sh[1::2], cm.s, cm.a, cm.weight, p.modal_settings.cutoff_frequency, "", Rr)

fmax = float(sys.argv[1]) if len(sys.argv) > 1 else 500.0
factors = [float(x) for x in sys.argv[2].split(",")] if len(sys.argv) > 2 else [1.2, 1.3, 1.5, 1.75]
kinds = sys.argv[3].split(",") if len(sys.argv) > 3 else ["diag", "block", "ext", "ext2", "ext2it"]
nom = CrossingPanel(modal=ModalSettings(max_frequency=fmax))
nom._basis_modes()
pairs = [(37.2, 37.2), (47.2, 47.2), (50.2, 50.2), (47.2, 50.2), (37.2, 47.2), (47.2, 48.5)]
f = np.linspace(0, fmax, 2 * int(fmax) + 1)
xg = np.array([37.2, 42.0, 45.0, 47.2, 48.0, 50.2, 54.0])
xe = np.array([x for x, _ in pairs]); xr = np.array([y for _, y in pairs])
for label, p in (("nominal", nom), ("60 kN/mm", nom.with_pad_stiffness({"transition": 60e6})), ("480 kN/mm", nom.with_pad_stiffness({"transition": 480e6}))):
    red = p._reduced()
    t = time.perf_counter(); ref = complex_modes(red.omega, red.C_reduced); tref = time.perf_counter() - t
    mdr = md_of(p, red, ref)
    er = R.receptance(mdr, xe, xr, f)
    Gr = R.moving_green_functions(mdr, 100/3.6, xg, 0.1, 1e-4)
    print(f"{label} ({fmax:g} Hz model, N={red.omega.size}, full complex {tref:.2f}s)")
    for cf in factors:
        nc = int(np.searchsorted(red.omega, 2*np.pi*cf*fmax, side='right'))
        for kind in kinds:
            t = time.perf_counter(); cm = variant(red.omega, red.C_reduced, nc, kind); tt = time.perf_counter() - t
            md = md_of(p, red, cm)
            e = R.receptance(md, xe, xr, f)
            mag = np.abs(np.abs(e) / np.abs(er) - 1)
            ph = np.abs(np.angle(e / er)) * 180 / np.pi
            crossrel = (np.abs(e - er)[3:].max(1) / np.abs(er[3:]).max(1)).max()
            G = R.moving_green_functions(md, 100/3.6, xg, 0.1, 1e-4)
            peak = np.abs(np.abs(G).max(1) / np.abs(Gr).max(1) - 1).max()
            shape = np.abs(G - Gr).max() / np.abs(Gr).max()
            sc = np.abs(R.receptance(md, xg, xg, 0.0).real / R.receptance(mdr, xg, xg, 0.0).real - 1).max()
            print(f"  cf {cf:4.2f} {kind:6s} N'={nc:4d} t={tt:.2f}s | point |e| {mag[:3].max():.2e} phase {ph[:3].max():.3f} deg"
                  f" | cross (rel to max) {crossrel:.2e} | GF peak {peak:.2e} shape {shape:.2e} | static {sc:.1e}", flush=True)
