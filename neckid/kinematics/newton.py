"""Batched Newton and Gauss-Newton solvers shared by the statics and kinematics models.

Three models of the project solve many small, independent nonlinear systems at
once: the rod's shooting problem (:mod:`neckid.twin.rod`, six unknowns per
pose), the spring neck's equilibrium (:mod:`neckid.kinematics.spring`, Section
4.1) and the Gauss-Newton direct kinematics of Equation 4.11
(:func:`neckid.kinematics.constant_curvature.forward_newton`). They share this
module's three pieces:

* :func:`fd_jacobian`: a forward- or central-difference Jacobian with every
  direction stacked into ONE call of the residual (one pass over a batch of
  k m or 2 k m problems instead of k or 2 k passes);
* :func:`solve_steps`: the batched linear solve of each problem's step, with a
  per-problem fallback: a problem whose matrix is singular gets its own
  minimum-norm least-squares step (Moore-Penrose pseudo-inverse), and one that
  is not finite gets NaN; the other problems keep the LU solution they would
  get alone;
* :func:`damped_newton` (square systems, backtracking on the max-norm of the
  residual) and :func:`gauss_newton` (over-determined systems, full steps,
  stopped by the step size), both iterating only their unconverged problems
  and returning per-problem convergence masks.

The residual callback is ``residual(idx, x) -> r``: ``idx`` (m,) names the
batch members whose unknowns are the rows of ``x`` (m, k), so per-problem data
(a payload, a tip load) can be looked up; rows must not depend on each other.
All arrays are float64.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

__all__ = ["NewtonResult", "Residual", "fd_jacobian", "solve_steps", "max_norm",
           "damped_newton", "gauss_newton"]

#: ``residual(idx, x)`` -> (m, p) misfits of the problems ``idx`` at unknowns x (m, k).
Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]


class NewtonResult(NamedTuple):
    """Result of :func:`damped_newton` or :func:`gauss_newton`.

    Attributes:
        x: (n, k) the last iterate of every problem.
        residual: (n, p) the residual at ``x``.
        error: (n,) its max-norm (inf where it is not finite).
        converged: (n,) bool, by the solver's own criterion.
        iterations: (n,) iterations spent on each problem.
    """

    x: np.ndarray
    residual: np.ndarray
    error: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


def max_norm(r: np.ndarray) -> np.ndarray:
    """Row-wise max |r|, with inf for a row that is not finite."""
    n = np.abs(r).max(axis=1)
    return np.where(np.isfinite(n), n, np.inf)


def fd_jacobian(residual: Residual, idx: np.ndarray, x: np.ndarray, steps: np.ndarray,
                r: np.ndarray | None = None, stacked: bool = True) -> np.ndarray:
    """Finite-difference Jacobian of ``residual`` at x, all directions in one call.

    Args:
        residual: see the module docstring.
        idx: (m,) the problems; x: (m, k) their unknowns.
        steps: (k,) difference step per unknown.
        r: the residual at x (m, p): given, a forward difference; None, a
            central difference (twice the evaluations, second-order accurate).
        stacked: evaluate all directions in one call (fewer passes); False,
            one call per direction, for a residual whose round-off depends on
            the batch size (a BLAS product over rows), where the iterates must
            stay those of a per-direction loop.

    Returns:
        (m, p, k) with J[:, :, j] = d r / d x_j.
    """
    m, k = x.shape
    steps = np.asarray(steps, float)
    if not stacked:
        J = None
        for j in range(k):
            e = np.zeros(k)
            e[j] = steps[j]
            if r is None:
                col = (residual(idx, x + e) - residual(idx, x - e)) / (2.0 * steps[j])
            else:
                col = (residual(idx, x + e) - r) / steps[j]
            if J is None:
                J = np.empty((m, col.shape[1], k))
            J[:, :, j] = col
        return J
    h = np.diag(steps)
    if r is not None:
        xs = (x[None, :, :] + h[:, None, :]).reshape(k * m, k)
        rs = residual(np.tile(idx, k), xs).reshape(k, m, -1)
        return ((rs - r[None]) / steps[:, None, None]).transpose(1, 2, 0)
    xs = np.concatenate([x[None, :, :] + h[:, None, :], x[None, :, :] - h[:, None, :]])
    rs = residual(np.tile(idx, 2 * k), xs.reshape(2 * k * m, k)).reshape(2, k, m, -1)
    return ((rs[0] - rs[1]) / (2.0 * steps[:, None, None])).transpose(1, 2, 0)


def solve_steps(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-problem solutions of A_i x_i = b_i for square A (m, k, k), b (m, k).

    Problems with a non-finite A_i or b_i get NaN. The others are solved by one
    batched LU (``numpy.linalg.solve``); when one of them is singular, LU fails
    for the whole batch, and then only the singular problems (smallest singular
    value at or below k eps times the largest) take the minimum-norm
    least-squares solution pinv(A_i) b_i, each its own. A nonsingular problem's
    answer is thus the one it gets when solved alone.
    """
    good = np.isfinite(A).all(axis=(1, 2)) & np.isfinite(b).all(axis=1)
    if good.all():  # the common case: no copies
        g, Ag, bg = np.arange(b.shape[0]), A, b
        try:
            return np.linalg.solve(A, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            out = np.empty(b.shape)
    else:
        out = np.full(b.shape, np.nan)
        if not good.any():
            return out
        g = np.flatnonzero(good)
        Ag, bg = A[g], b[g]
        try:
            out[g] = np.linalg.solve(Ag, bg[..., None])[..., 0]
            return out
        except np.linalg.LinAlgError:
            pass
    s = np.linalg.svd(Ag, compute_uv=False)
    singular = s[:, -1] <= A.shape[-1] * np.finfo(float).eps * s[:, 0]
    regular = np.flatnonzero(~singular)
    if regular.size:
        try:
            out[g[regular]] = np.linalg.solve(Ag[regular], bg[regular][..., None])[..., 0]
        except np.linalg.LinAlgError:  # nearly singular beyond the SVD test: pinv them too
            singular[:] = True
    sing = np.flatnonzero(singular)
    if sing.size:
        out[g[sing]] = np.einsum("mij,mj->mi", np.linalg.pinv(Ag[sing]), bg[sing])
    return out


def damped_newton(residual: Residual, x0: np.ndarray, steps: np.ndarray, *, tol: float,
                  max_iter: int, central: bool = False, halvings: int = 8,
                  accept_last: bool = False, stall_factor: float = 1e3,
                  stacked: bool = True) -> NewtonResult:
    """Newton's method with backtracking, vectorised over independent square systems.

    Each iteration takes, for every active problem, the step dx = -J^-1 r
    (:func:`solve_steps`; a singular J gets its least-squares step), then halves
    it (up to ``halvings`` times) until the max-norm of the residual falls.
    A problem leaves the active set when its error is at most ``tol``, when
    its step is not finite, or when the line search finds no descent: with
    ``accept_last`` False the problem then stops where it is; with
    ``accept_last`` True the last, shortest trial is taken anyway (this lets
    Newton cross a kink of the residual, such as a cable going slack) and the
    problem stops only once it is within ``stall_factor * tol``.

    Args:
        residual: see the module docstring.
        x0: (n, k) start.
        steps: (k,) finite-difference steps of the Jacobian.
        tol: convergence threshold on the max-norm of the residual.
        max_iter: iteration cap.
        central: central instead of forward differences.
        stacked: see :func:`fd_jacobian`.

    Returns:
        :class:`NewtonResult`; ``converged`` is ``error <= tol`` with
        ``accept_last`` False, ``error <= stall_factor * tol`` with it True.
    """
    x = np.array(x0, float, copy=True)
    n = x.shape[0]
    all_idx = np.arange(n)
    r = np.asarray(residual(all_idx, x), float)
    err = max_norm(r)
    iters = np.zeros(n, int)
    active = err > tol
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        m_ = idx.size
        xa, ra, err_a = x[idx], r[idx], err[idx]
        J = fd_jacobian(residual, idx, xa, steps, None if central else ra, stacked)
        dx = solve_steps(J, -ra)
        failed = ~np.isfinite(dx).all(axis=1)
        dx[failed] = 0.0
        step = np.ones(m_)
        accepted = np.zeros(m_, bool)
        pending = np.flatnonzero(~failed) if not accept_last else np.arange(m_)
        x_new, r_new, e_new = xa.copy(), ra.copy(), err_a.copy()
        for ls in range(halvings + 1):
            if pending.size == 0:
                break
            xt = xa[pending] + step[pending, None] * dx[pending]
            rt = residual(idx[pending], xt)
            et = max_norm(rt)
            ok = et < err_a[pending]
            if accept_last and ls == halvings:
                ok[:] = True
            good = pending[ok]
            x_new[good], r_new[good], e_new[good] = xt[ok], rt[ok], et[ok]
            accepted[good] = True
            pending = pending[~ok]
            step[pending] *= 0.5
        x[idx], r[idx], err[idx] = x_new, r_new, e_new
        iters[idx] += 1
        if accept_last:
            stalled = e_new >= err_a
            active[idx] = (e_new > tol) & ~(stalled & (e_new < stall_factor * tol))
        else:
            active[idx] = (e_new > tol) & accepted & ~failed
    limit = stall_factor * tol if accept_last else tol
    return NewtonResult(x, r, err, err <= limit, iters)


def gauss_newton(residual: Residual, x0: np.ndarray, steps: np.ndarray, *, tol: float,
                 max_iter: int, stacked: bool = True) -> NewtonResult:
    """Gauss-Newton for over-determined least squares, vectorised over problems.

    Full steps dx = -(J^T J)^-1 J^T r with a central-difference J
    (:func:`fd_jacobian`) and the per-problem solve of :func:`solve_steps`
    (a rank-deficient J takes the minimum-norm step). A problem stops when
    max |dx| <= ``tol`` (its ``converged`` flag) or at ``max_iter``.
    ``stacked``: see :func:`fd_jacobian`.

    Returns:
        :class:`NewtonResult` with the residual at the final iterate.
    """
    x = np.array(x0, float, copy=True)
    n = x.shape[0]
    iters = np.zeros(n, int)
    converged = np.zeros(n, bool)
    stopped = np.zeros(n, bool)  # a non-finite step: the problem cannot improve
    for _ in range(max_iter):
        idx = np.flatnonzero(~(converged | stopped))
        if idx.size == 0:
            break
        xa = x[idx]
        r = residual(idx, xa)
        J = fd_jacobian(residual, idx, xa, steps, None, stacked)
        JtJ = np.einsum("nik,nil->nkl", J, J)
        Jtr = np.einsum("nik,ni->nk", J, r)
        delta = solve_steps(JtJ, Jtr)
        bad = ~np.isfinite(delta).all(axis=1)
        delta[bad] = 0.0
        x[idx] = xa - delta
        iters[idx] += 1
        converged[idx] = (np.max(np.abs(delta), axis=-1) <= tol) & ~bad
        stopped[idx] = bad
    r = residual(np.arange(n), x)
    return NewtonResult(x, r, max_norm(r), converged, iters)
