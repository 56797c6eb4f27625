"""The element-averaged membrane strain: a cure of membrane locking (model.membrane = "average").

The `full` energy density holds the membrane term (EA/2) eps^2 with the axial Green strain
eps = a + (a^2 + c^2)/2, a = u', c = v'. The element's axial displacement is linear, so a is
constant over an element while c^2 is a polynomial of degree 4: inextensible bending
(eps = 0 along the element) cannot be represented, and a coarse mesh is too stiff once the
slopes matter (membrane locking; on SlewFlexible-v0 the Eq. 39 peak is 7 % low at 8 elements,
benchmarks/mesh.py). Replacing eps in that term by its element mean

    eps_bar_e = (1 / L_e) sum_{p in e} w_p eps_p

changes the non-linear energy by

    dU = (EA / 2) sum_p w_p (eps_bar_e^2 - eps_p^2) = (EA / 2) (L_e eps_bar_e^2 - sum_p w_p eps_p^2) <= 0,

which vanishes where eps is uniform over each element and as the mesh is refined (the mean of a
smooth field converges to it), so the averaged model converges to the same limit. The
quadratic part (EA/2) a^2 of the term is unchanged (a is constant per element), so the linear
model, K and the modes are exactly those of the pointwise energy. Functions here give the
correction dU and its derivatives, added by `model` to those of the pointwise density.

Shapes: s (B, 4, P) strains at the P = n_e n_q points (element-major), w (P,) point weights, EA
(S, 1) with S = 1 or B.
"""

from __future__ import annotations

import numpy as np


def _eps(s: np.ndarray, w: np.ndarray, n_elem: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """eps_p (B, P), eps_bar_e repeated at each point of element e (B, P), and d eps / d s (B, 4, P)."""
    a, c = s[..., 0, :], s[..., 1, :]
    eps = a + 0.5 * (a * a + c * c)
    nq = w.size // n_elem
    Le = w[:nq].sum()
    bar = (eps * w).reshape(eps.shape[:-1] + (n_elem, nq)).sum(-1) / Le
    d = np.zeros_like(s)
    d[..., 0, :] = 1.0 + a
    d[..., 1, :] = c
    return eps, np.repeat(bar, nq, axis=-1), d


def energy(s: np.ndarray, w: np.ndarray, n_elem: int, EA: np.ndarray) -> np.ndarray:
    """dU [J], (B,)."""
    eps, bar, _ = _eps(s, w, n_elem)
    return 0.5 * (EA * (bar * bar - eps * eps)) @ w


def gradient(s: np.ndarray, w: np.ndarray, n_elem: int, EA: np.ndarray) -> np.ndarray:
    """d dU / d s_p divided by w_p: EA (eps_bar - eps_p) d eps_p / d s, (B, 4, P) (as strain_energy.gradient)."""
    eps, bar, d = _eps(s, w, n_elem)
    return (EA * (bar - eps))[..., None, :] * d


def tangent(s: np.ndarray, w: np.ndarray, n_elem: int, EA: np.ndarray, T: np.ndarray) -> np.ndarray:
    """d^2 dU / d q^2 [N/m], (B, n, n), with T (S, n, 4, P) the strain map (strains = q T), or its
    projection on a basis (B, k, 4, P), which gives the projected tangent (B, k, k).

    Pointwise part w_p EA [(eps_bar - eps_p) d2eps - d eps_p d eps_p^T] (d2eps = 1 on a and c)
    and, from the mean, the element-wise rank-one part (EA / L_e) G_e G_e^T with
    G_e = sum_{p in e} w_p T_p d eps_p."""
    eps, bar, d = _eps(s, w, n_elem)
    B, P = eps.shape
    nq = P // n_elem
    Le = w[:nq].sum()
    EAb = np.broadcast_to(np.asarray(EA, float).reshape(-1, 1), (B, 1))
    ws = w * EAb  # (B, P)
    Tb = np.broadcast_to(T, (B,) + T.shape[1:])  # (B, n, 4, P)
    # pointwise: sum_p ws_p [(bar - eps)_p (T_a T_a^T + T_c T_c^T) - (T d)_p (T d)_p^T]
    Td = np.einsum("bnkp,bkp->bnp", Tb, d)  # (B, n, P): T_p d eps_p
    diff = ws * (bar - eps)
    K = np.einsum("bnp,bmp->bnm", Tb[:, :, 0, :] * diff[:, None, :], Tb[:, :, 0, :])
    K += np.einsum("bnp,bmp->bnm", Tb[:, :, 1, :] * diff[:, None, :], Tb[:, :, 1, :])
    K -= np.einsum("bnp,bmp->bnm", Td * ws[:, None, :], Td)
    G = (Td * w).reshape(B, -1, n_elem, nq).sum(-1)  # (B, n, n_e)
    K += (EAb[:, :, None] / Le) * np.einsum("bne,bme->bnm", G, G)
    return K
