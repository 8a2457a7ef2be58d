"""The shared batched Newton helpers (neckid/kinematics/newton.py) against closed forms."""

import numpy as np

from neckid.kinematics.newton import damped_newton, fd_jacobian, gauss_newton, solve_steps


def test_solve_steps_gives_each_problem_its_own_answer_when_one_is_singular():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 4, 4))
    b = rng.normal(size=(5, 4))
    A[2] = np.outer(rng.normal(size=4), rng.normal(size=4))      # rank 1
    A[4, 1, 1] = np.nan
    x = solve_steps(A, b)
    for k in (0, 1, 3):
        assert np.allclose(x[k], np.linalg.solve(A[k], b[k]), rtol=1e-13, atol=0)
    # The singular one: the minimum-norm least-squares solution, its own.
    assert np.allclose(x[2], np.linalg.lstsq(A[2], b[2], rcond=None)[0], atol=1e-12)
    assert np.isnan(x[4]).all()


def test_fd_jacobian_forward_and_central_match_the_analytic_one():
    def residual(idx, x):
        return np.stack([np.sin(x[:, 0]) * x[:, 1], x[:, 0] ** 2 + idx, np.exp(x[:, 1])], axis=1)

    x = np.array([[0.3, -1.2], [1.1, 0.4]])
    idx = np.arange(2)
    J = np.zeros((2, 3, 2))
    J[:, 0, 0] = np.cos(x[:, 0]) * x[:, 1]
    J[:, 0, 1] = np.sin(x[:, 0])
    J[:, 1, 0] = 2 * x[:, 0]
    J[:, 2, 1] = np.exp(x[:, 1])
    central = fd_jacobian(residual, idx, x, np.full(2, 1e-6))
    forward = fd_jacobian(residual, idx, x, np.full(2, 1e-7), residual(idx, x))
    assert np.allclose(central, J, atol=1e-9)
    assert np.allclose(forward, J, atol=1e-6)


def test_damped_newton_solves_a_batch_of_cubics_and_stops_the_hopeless_one():
    # x^3 - c = 0 per problem; the last has a residual with no root (x^2 + 1).
    c = np.array([1.0, 8.0, -27.0, 0.5, 0.0])

    def residual(idx, x):
        r = x ** 3 - c[idx, None]
        return np.where((idx == 4)[:, None], x * x + 1.0, r)

    sol = damped_newton(residual, np.full((5, 1), 2.0), np.array([1e-7]), tol=1e-12,
                        max_iter=60, central=True)
    assert np.allclose(sol.x[:4, 0], np.cbrt(c[:4]), atol=1e-12)
    assert sol.converged[:4].all() and not sol.converged[4]
    assert sol.iterations[4] < 60


def test_gauss_newton_fits_a_circle_centre_per_problem():
    rng = np.random.default_rng(0)
    centres = rng.normal(size=(4, 2))
    t = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    pts = centres[:, None, :] + np.stack([np.cos(t), np.sin(t)], axis=-1)[None]

    def residual(idx, x):
        return np.linalg.norm(pts[idx] - x[:, None, :], axis=-1) - 1.0

    sol = gauss_newton(residual, centres + 0.2, np.full(2, 1e-7), tol=1e-14, max_iter=50)
    assert sol.converged.all()
    assert np.allclose(sol.x, centres, atol=1e-10)
