"""Assembly of element arrays on the uniform chain mesh, and the free-dof map.

Global dofs are ordered node by node, (u, v, theta) per node: node i holds 3i, 3i+1, 3i+2.
Element e couples nodes e and e+1, i.e. the six consecutive global dofs 3e ... 3e+5.
"""

from __future__ import annotations

import numpy as np

DOFS_PER_NODE = 3
U, V, THETA = 0, 1, 2


def n_dofs(n_elem: int) -> int:
    """Number of global dofs before boundary conditions."""
    return DOFS_PER_NODE * (n_elem + 1)


def element_dofs(n_elem: int) -> np.ndarray:
    """Global dof indices of every element, shape (n_e, 6)."""
    return DOFS_PER_NODE * np.arange(n_elem)[:, None] + np.arange(6)[None, :]


def matrix(Ke: np.ndarray, n_elem: int) -> np.ndarray:
    """Assemble element matrices (S, 6, 6) (the same for every element) or (S, n_e, 6, 6)."""
    S = Ke.shape[0]
    if Ke.ndim == 3:
        Ke = np.broadcast_to(Ke[:, None], (S, n_elem, 6, 6))
    n = n_dofs(n_elem)
    K = np.zeros((S, n, n))
    dofs = element_dofs(n_elem)
    np.add.at(K, (slice(None), dofs[:, :, None], dofs[:, None, :]), Ke)
    return K


def vector(fe: np.ndarray, n_elem: int) -> np.ndarray:
    """Assemble element vectors (..., n_e, 6) into global vectors (..., n_dof).

    The chain mesh makes this two slice additions: the first half of each element vector
    lands on its left node, the second half on its right node.
    """
    lead = fe.shape[:-2]
    f = np.zeros(lead + (n_dofs(n_elem),))
    f[..., : 3 * n_elem] += fe[..., :3].reshape(lead + (-1,))
    f[..., 3:] += fe[..., 3:].reshape(lead + (-1,))
    return f


def gather(q_full: np.ndarray, n_elem: int) -> np.ndarray:
    """Element dof vectors (..., n_e, 6) from global vectors (..., n_dof)."""
    return q_full[..., element_dofs(n_elem)]


def free_dofs(n_elem: int, rigid_hub: bool) -> np.ndarray:
    """Dofs kept after u(0) = 0 (always) and v(0) = theta(0) = 0 (rigid hub only)."""
    fixed = [U, V, THETA] if rigid_hub else [U]
    return np.setdiff1d(np.arange(n_dofs(n_elem)), fixed)
