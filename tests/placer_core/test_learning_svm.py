import warnings

import numpy as np
import pytest
from scipy.optimize import minimize
from sklearn.datasets import make_classification
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils.estimator_checks import check_estimator

from placer_core.learning import IndependentSVMs, PlacementSVM, SharedSparsitySVM, auc, dirty_svm_solve
from placer_core.learning.shared_sparsity import project_box_l1_columns, project_l1_ball_columns

P = 60


def _tasks(n_tasks=10, n_per=30, seed=0):
    """Tasks sharing a 4-feature support (weights vary per task) plus one own feature each."""
    rng = np.random.default_rng(seed)
    base = np.zeros(P)
    base[:4] = [2.0, -2.0, 1.5, -1.5]

    def one(n, own):
        th = base.copy()
        th[:4] *= rng.uniform(0.6, 1.4, 4)
        th[4 + own] = 1.0
        X = rng.normal(size=(n, P))
        return X, np.sign(X @ th + 0.3 * rng.normal(size=n))

    Xs, ys, ts = zip(*[(*one(n_per, k), np.full(n_per, k)) for k in range(n_tasks)], strict=True)
    Xt, yt = one(2000, 20)  # held-out task: own feature never seen
    return np.vstack(Xs), np.concatenate(ys), np.concatenate(ts), Xt, yt


def test_placement_svm_check_estimator():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        check_estimator(PlacementSVM(random_state=0))


def test_placement_svm_learns_linear_and_quadratic():
    X, y = make_classification(600, 20, n_informative=6, random_state=0)
    y = 2 * y - 1
    m = PlacementSVM(class_weight="balanced", random_state=0).fit(X[:400], y[:400])
    assert auc(y[400:], m.decision_function(X[400:])) > 0.8
    assert set(np.unique(m.predict(X[400:]))) <= {-1, 1}
    # a ring: only the degree-2 kernel separates it
    rng = np.random.default_rng(0)
    Xr = rng.normal(size=(600, 5))
    yr = np.where(Xr[:, 0] ** 2 + Xr[:, 1] ** 2 > 1.4, 1, -1)
    lin = PlacementSVM(random_state=0).fit(Xr[:400], yr[:400])
    poly = PlacementSVM(kernel="poly", random_state=0).fit(Xr[:400], yr[:400])
    assert auc(yr[400:], poly.decision_function(Xr[400:])) > 0.95
    assert auc(yr[400:], lin.decision_function(Xr[400:])) < 0.7


def test_shared_beats_independent_on_held_out_task():
    X, y, t, Xt, yt = _tasks()
    shared = SharedSparsitySVM(C=0.1, lambda_s=2.0, lambda_b=2.0, tol=1e-5).fit(X, y, t)
    indep = IndependentSVMs(C=0.1, random_state=0).fit(X, y, t)
    joint = PlacementSVM(C=0.1, random_state=0).fit(X, y)
    a_s = auc(yt, shared.decision_function(Xt))
    a_i = auc(yt, indep.decision_function(Xt))
    a_j = auc(yt, joint.decision_function(Xt))
    assert shared.converged_ and shared.duality_gap_ <= 1e-5
    assert a_s > a_i + 0.03, (a_s, a_i, a_j)
    assert a_s > 0.9
    # shared support is active in the B part, most noise features are not
    active = np.abs(shared.B_).max(axis=0) > 1e-8
    assert active[:4].all() and active[24:].mean() < 0.99
    # SESO: with tasks, seen rows use their own model
    own = shared.decision_function(X[:30], tasks=t[:30])
    d0 = shared.task_decisions(X[:30])[:, 0]
    assert np.allclose(own, (d0 - shared.mu_[0]) / shared.sigma_[0])


def test_majority_voting_and_skipped_tasks():
    X, y, t, Xt, yt = _tasks(n_tasks=4, n_per=40, seed=1)
    y = y.copy()
    y[t == 3] = 1  # a one-class task cannot train its own model
    m = IndependentSVMs(voting="majority", random_state=0).fit(X, y, t)
    assert list(m.skipped_tasks_) == [3] and len(m.models_) == 3
    assert auc(yt, m.decision_function(Xt)) > 0.75
    with pytest.raises(ValueError, match="class"):
        IndependentSVMs().fit(X[:5], np.ones(5), t[:5])


def test_dirty_solver_gap_is_a_certificate():
    X, y, t, _, _ = _tasks(n_tasks=5, n_per=40, seed=2)
    Xs = (X - X.mean(0)) / X.std(0)
    res = dirty_svm_solve(Xs, y, t, 5, C=1.0, lambda_s=0.5, lambda_b=1.0, tol=1e-8, max_iter=50000)
    assert res["converged"] and 0 <= res["gap"] <= 1e-8
    assert res["dual"] <= res["primal"] + 1e-9
    # A loose run is never better than the tight optimum and its gap bounds its suboptimality.
    loose = dirty_svm_solve(Xs, y, t, 5, C=1.0, lambda_s=0.5, lambda_b=1.0, tol=1e-2)
    assert loose["primal"] >= res["primal"] - 1e-9
    assert loose["primal"] - res["primal"] <= loose["primal"] - loose["dual"] + 1e-9


def test_dirty_solver_matches_lbfgs_without_penalties():
    X, y, t, _, _ = _tasks(n_tasks=3, n_per=40, seed=3)
    Xs = ((X - X.mean(0)) / X.std(0))[:, :10]
    C = 0.5
    res = dirty_svm_solve(Xs, y, t, 3, C=C, lambda_s=0.0, lambda_b=0.0, tol=1e-9, max_iter=50000)

    def f(z):
        th, b = z[:30].reshape(3, 10), z[30:]
        m = y * (np.einsum("np,np->n", Xs, th[t]) + b[t])
        sl = np.maximum(0, 1 - m)
        g_th = th.copy()
        np.add.at(g_th, t, (-2 * C * sl * y)[:, None] * Xs)
        g_b = np.bincount(t, -2 * C * sl * y, minlength=3)
        return 0.5 * np.sum(th**2) + C * np.sum(sl**2), np.concatenate([g_th.ravel(), g_b])

    ref = minimize(f, np.zeros(33), jac=True, method="L-BFGS-B", options={"gtol": 1e-10, "maxiter": 5000})
    assert res["primal"] == pytest.approx(ref.fun, rel=1e-7)
    assert np.allclose(res["S"] + res["B"], ref.x[:30].reshape(3, 10), atol=1e-4)


def test_projections():
    rng = np.random.default_rng(0)
    V = rng.normal(size=(6, 40)) * 2
    P1 = project_l1_ball_columns(V, 1.5)
    assert np.all(np.abs(P1).sum(0) <= 1.5 + 1e-9)
    # optimality: moving towards another feasible point never gets closer to V
    Q = project_l1_ball_columns(rng.normal(size=(6, 40)), 1.5)
    assert np.all(np.sum((V - P1) * (Q - P1), axis=0) <= 1e-9)
    P2 = project_box_l1_columns(V, 0.4, 1.5)
    assert np.all(np.abs(P2) <= 0.4 + 1e-12) and np.all(np.abs(P2).sum(0) <= 1.5 + 1e-9)
    Q2 = project_box_l1_columns(rng.normal(size=(6, 40)), 0.4, 1.5)
    assert np.all(np.sum((V - P2) * (Q2 - P2), axis=0) <= 1e-7)


def test_shared_poly_kernel_runs_and_warns_when_capped():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(360, 8))
    y = np.where(X[:, 0] ** 2 + X[:, 1] ** 2 > 1.4, 1, -1)
    t = np.repeat([0, 1, 2], 120)
    Xt = rng.normal(size=(1000, 8))
    yt = np.where(Xt[:, 0] ** 2 + Xt[:, 1] ** 2 > 1.4, 1, -1)
    m = SharedSparsitySVM(kernel="poly", poly_components=8, C=0.1, lambda_s=1.0, lambda_b=1.0, random_state=0)
    m.fit(X, y, t)
    assert m.coef_.shape == (3, 8 + 36) and m.converged_
    assert auc(yt, m.decision_function(Xt)) > 0.95
    lin = SharedSparsitySVM(C=0.1, lambda_s=1.0, lambda_b=1.0).fit(X, y, t)
    assert auc(yt, lin.decision_function(Xt)) < 0.7
    with pytest.warns(ConvergenceWarning):
        SharedSparsitySVM(C=10.0, lambda_s=0.01, lambda_b=0.01, tol=1e-12, max_iter=20).fit(X, y, t)
