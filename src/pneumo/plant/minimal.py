"""Minimal realisations and clean transfer functions of linear models, with numpy alone.

A plant linearized about an operating point carries modes that one input cannot move
or one output cannot see: the mass of a chamber shut in by a closed valve (a pole at
zero that no input reaches), the temperature of a volume nobody measures.  Those
modes make ``dcgain`` infinite or ``nan`` and leave round-off terms (1e-14) in a
transfer function's coefficients.  The reduction here removes them with orthogonal
transformations (a controllability staircase, then the same on the dual system),
as SLICOT's ``TB01PD`` does, so it needs no compiled add-on.

The staircase: with orthonormal ``Q`` spanning the part of the state space reached so
far (starting from the range of ``B``), the next block is the part of ``A Q_last``
orthogonal to it; the rank of each block is decided by its singular values against
a tolerance relative to ``||A||`` and ``||B||`` of the *scaled* model (states scaled
to their typical size first, since pressures of 1e5 Pa and positions of 0.1 m would
otherwise set the ranks).  The controllable subspace is reached after at most ``n``
blocks (C.-T. Chen, *Linear System Theory and Design*, 3rd ed., 1999, section 6.4).
"""

from __future__ import annotations

import numpy as np

#: singular values below this fraction of the scaled model's norm count as zero
RANK_TOL = 1e-9
#: a coefficient whose term, at the system's typical frequency, is below this fraction
#: of the largest term is round-off
COEFF_TOL = 1e-9


def controllable_part(A: np.ndarray, B: np.ndarray, C: np.ndarray, tol: float = RANK_TOL
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Q' A Q, Q' B, C Q)`` on the controllable subspace, ``Q`` orthonormal.

    >>> A = np.array([[-1.0, 0.0], [0.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> Ar, Br, Cr = controllable_part(A, B, np.array([[1.0, 1.0]]))
    >>> Ar.shape, round(float(Ar[0, 0]), 12)
    ((1, 1), -1.0)
    """
    n = A.shape[0]
    norm = max(float(np.linalg.norm(A, 2)), float(np.linalg.norm(B, 2)), 1e-300)
    Q = np.zeros((n, 0))
    block = B.astype(float)
    while Q.shape[1] < n:
        # orthogonalise twice: one Gram-Schmidt pass loses orthogonality in round-off
        for _ in range(2):
            block = block - Q @ (Q.T @ block)
        if block.size == 0:
            break
        U, s, _ = np.linalg.svd(block, full_matrices=False)
        rank = int(np.sum(s > tol * norm))
        if rank == 0:
            break
        new = U[:, :rank]
        Q = np.hstack([Q, new])
        block = A @ new
    return Q.T @ A @ Q, Q.T @ B, C @ Q


def minimal_realisation(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                        scale: np.ndarray | None = None, tol: float = RANK_TOL
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The controllable and observable part of ``(A, B, C, D)``.

    Parameters
    ----------
    A, B, C, D : ndarray
        The model, ``dx/dt = A x + B u``, ``y = C x + D u``.
    scale : ndarray, optional
        Typical size of every state, in its unit: the rank decisions are taken on the
        model in the states ``x / scale`` (the transfer function does not depend on it).
    tol : float
        Relative tolerance of the rank decisions [-].

    Returns
    -------
    tuple of ndarray
        ``(Ar, Br, Cr, D)`` with the same transfer function and no uncontrollable or
        unobservable mode.

    >>> A = np.diag([-2.0, 0.0, -5.0]); B = np.array([[1.0], [0.0], [1.0]])
    >>> C = np.array([[1.0, 1.0, 0.0]]); D = np.zeros((1, 1))
    >>> minimal_realisation(A, B, C, D)[0].shape   # only the mode at -2 is both
    (1, 1)
    """
    s = np.ones(A.shape[0]) if scale is None else np.asarray(scale, dtype=float)
    As = A * s[None, :] / s[:, None]
    Bs = B / s[:, None]
    Cs = C * s[None, :]
    Ac, Bc, Cc = controllable_part(As, Bs, Cs, tol)
    Ao, Co_t, Bo_t = controllable_part(Ac.T, Cc.T, Bc.T, tol)
    return Ao.T, Bo_t.T, Co_t.T, D.copy()


def _clean(coeffs: np.ndarray, w: float) -> np.ndarray:
    """Zero the coefficients (highest power first) whose term at ``s = w`` is round-off,
    and drop leading zeros."""
    c = np.array(coeffs, dtype=float)
    powers = np.arange(c.size - 1, -1, -1)
    terms = np.abs(c) * w ** powers
    if terms.max() > 0.0:
        c[terms < COEFF_TOL * terms.max()] = 0.0
    nonzero = np.flatnonzero(c)
    return c[nonzero[0]:] if nonzero.size else np.zeros(1)


def transfer_function(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and monic denominator (highest power first) of a SISO model, exact
    zeros where the model's round-off left 1e-14 terms.

    >>> num, den = transfer_function(np.array([[-3.0]]), np.array([[2.0]]),
    ...                              np.array([[1.0]]), np.zeros((1, 1)))
    >>> num.tolist(), den.tolist()
    ([2.0], [1.0, 3.0])
    """
    from scipy.signal import ss2tf

    if A.shape[0] == 0:
        return np.array([float(D[0, 0])]), np.ones(1)
    num, den = ss2tf(A, B, C, D)
    poles = np.linalg.eigvals(A)
    moving = np.abs(poles[np.abs(poles) > 0.0])
    w = float(np.median(moving)) if moving.size else 1.0
    lead = den[0]
    return _clean(num[0] / lead, w), _clean(den / lead, w)


def dc_gain(num: np.ndarray, den: np.ndarray) -> float:
    """The steady-state gain ``num(0) / den(0)``: ``inf`` for a true integrator, ``nan``
    never.

    >>> dc_gain(np.array([2.0]), np.array([1.0, 3.0]))
    0.6666666666666666
    >>> dc_gain(np.array([1.0]), np.array([1.0, 0.0]))
    inf
    """
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    # a zero at the origin cancelling a pole there: the gain is the next terms' ratio
    while num.size > 1 and den.size > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    n0, d0 = float(num[-1]), float(den[-1])
    if d0 == 0.0:
        return float("inf") if n0 != 0.0 else 0.0
    return n0 / d0
