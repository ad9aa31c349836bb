"""Shared-sparsity max-margin learning (the paper's eq. "dirty", after Jalali et al.).

For tasks ``i = 1..r`` with weights ``theta_i = S_i + B_i`` and biases ``b_i``::

    min  sum_i ( 1/2 ||theta_i||^2 + C sum_j w_j l(y_j (theta_i . x_j + b_i)) )
         + lambda_S ||S||_{1,1} + lambda_B ||B||_{1,inf}

with ``||S||_{1,1} = sum_ij |S_ij|``, ``||B||_{1,inf} = sum_features max_tasks |B|``, and the
loss ``l(m) = max(0, 1 - m)^2`` (the *squared* hinge). Deviation from the paper: the paper
uses the hinge; the squared hinge (LinearSVC's default loss, the "L2-SVM") makes the smooth
part differentiable with a Lipschitz gradient so that the problem is solved by an accelerated
proximal gradient method (FISTA with adaptive restart) with *exact* proximal operators:
soft-thresholding for ``||S||_{1,1}`` and, per feature (a row across tasks),
``prox_{t||.||_inf}(v) = v - P_{l1-ball(t)}(v)`` (Moreau) for ``||B||_{1,inf}``.

Termination is certified by a duality gap. The Fenchel dual is::

    D(alpha) = sum_j (alpha_j - alpha_j^2 / (4 C w_j)) - 1/2 dist(U(alpha), K)^2,
    U_i = sum_{j in task i} alpha_j y_j x_j,   alpha >= 0,   sum_{j in task i} alpha_j y_j = 0,
    K = {V : |V_ij| <= lambda_S, sum_i |V_ij| <= lambda_B for every feature j}

(``K`` is the unit ball of the dual of the infimal convolution of the two norms). From the
primal iterate, ``alpha_j = 2 C w_j max(0, 1 - m_j)``, rescaled per task and class so that the
equality constraint holds; weak duality gives ``D <= P* <= P``, and the solver stops when the
relative gap ``(P - D) / max(1, |P|) <= tol``. ``duality_gap_`` is that relative gap.

Kernels: ``"linear"``; ``"poly"`` = an explicit degree-2 feature map (all squares and pairwise
products plus the linear terms, the feature space of the ``(x.x' + 1)^2`` kernel up to
per-coordinate scaling) of the standardised features reduced by PCA to ``poly_components``
dimensions (default 16, i.e. 152 mapped features), standardised again. Sparsity then acts on
the mapped features.

At test time the task models vote as in :mod:`placer_core.learning.svm`.
"""

from __future__ import annotations

import warnings
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.decomposition import PCA
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler
from sklearn.utils.validation import check_is_fitted, validate_data

from placer_core.learning.svm import _check_binary, _score_stats, _tasks_or_single, vote

__all__ = ["SharedSparsitySVM", "project_l1_ball_columns", "project_box_l1_columns", "dirty_svm_solve"]

F64 = NDArray[np.float64]


def project_l1_ball_columns(V: F64, radius: float) -> F64:
    """Euclidean projection of every column of ``V`` onto ``{v : ||v||_1 <= radius}``.

    Args:
        V: (r, p) matrix; columns are projected independently.
        radius: >= 0.

    Returns:
        (r, p) projection (sort-based, exact).
    """
    A = np.abs(V)
    out = V.copy()
    inside = A.sum(axis=0) <= radius
    if inside.all():
        return out
    if radius <= 0:
        out[:, ~inside] = 0.0
        return out
    cols = np.flatnonzero(~inside)
    U = -np.sort(-A[:, cols], axis=0)
    css = np.cumsum(U, axis=0) - radius
    k = np.arange(1, U.shape[0] + 1)[:, None]
    cond = U - css / k > 0
    rho = cond.shape[0] - 1 - np.argmax(cond[::-1], axis=0)
    tau = css[rho, np.arange(cols.size)] / (rho + 1)
    out[:, cols] = np.sign(V[:, cols]) * np.maximum(A[:, cols] - tau, 0.0)
    return out


def project_box_l1_columns(V: F64, box: float, radius: float, iters: int = 100) -> F64:
    """Projection of every column onto ``{v : ||v||_inf <= box, ||v||_1 <= radius}`` (bisection).

    The projection is ``sign(v) clip(|v| - tau, 0, box)`` with the smallest ``tau >= 0`` meeting
    the l1 constraint; ``tau`` is found by bisection to ``2^-iters`` of its bracket.
    """
    A = np.abs(V)
    clipped = np.minimum(A, box)
    need = clipped.sum(axis=0) > radius
    if need.any():
        a = A[:, need]
        lo = np.zeros(a.shape[1])
        hi = a.max(axis=0)
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            s = np.clip(a - mid, 0.0, box).sum(axis=0)
            big = s > radius
            lo = np.where(big, mid, lo)
            hi = np.where(big, hi, mid)
        clipped[:, need] = np.clip(a - hi, 0.0, box)
    return np.sign(V) * clipped


class _Problem:
    """Data of one dirty-SVM problem, samples grouped by task through a sparse indicator."""

    def __init__(self, X: F64, y: F64, task: NDArray[np.intp], w: F64, r: int, C: float, ls: float, lb: float):
        self.X, self.y, self.task, self.r = X, y, task, r
        self.cw = C * w  # per-sample loss weight
        self.T = sp.csr_matrix((np.ones(X.shape[0]), (task, np.arange(X.shape[0]))), shape=(r, X.shape[0]))
        self.ls, self.lb = ls, lb

    def margins(self, theta: F64, b: F64) -> F64:
        return self.y * (np.einsum("np,np->n", self.X, theta[self.task]) + b[self.task])

    def smooth(self, S: F64, B: F64, b: F64) -> tuple[float, F64, F64]:
        """Smooth objective, gradient wrt theta (= wrt S and wrt B), gradient wrt b."""
        theta = S + B
        slack = np.maximum(0.0, 1.0 - self.margins(theta, b))
        f = 0.5 * float(np.sum(theta * theta)) + float(np.sum(self.cw * slack * slack))
        coef = -2.0 * self.cw * slack * self.y
        g_theta = theta + np.asarray(self.T @ (self.X * coef[:, None]))
        g_b = np.asarray(self.T @ coef).ravel()
        return f, g_theta, g_b

    def penalty(self, S: F64, B: F64) -> float:
        return self.ls * float(np.abs(S).sum()) + self.lb * float(np.abs(B).max(axis=0).sum())

    def primal(self, S: F64, B: F64, b: F64) -> float:
        return self.smooth(S, B, b)[0] + self.penalty(S, B)

    def dual(self, S: F64, B: F64, b: F64) -> float:
        """Dual objective at the dual point built from the primal iterate (a lower bound)."""
        slack = np.maximum(0.0, 1.0 - self.margins(S + B, b))
        alpha = 2.0 * self.cw * slack
        pos = self.y > 0
        sum_pos = np.bincount(self.task[pos], alpha[pos], minlength=self.r)
        sum_neg = np.bincount(self.task[~pos], alpha[~pos], minlength=self.r)
        ok = (sum_pos > 0) & (sum_neg > 0)
        target = np.where(ok, 0.5 * (sum_pos + sum_neg), 0.0)
        scale_pos = np.divide(target, sum_pos, out=np.zeros(self.r), where=sum_pos > 0)
        scale_neg = np.divide(target, sum_neg, out=np.zeros(self.r), where=sum_neg > 0)
        alpha = alpha * np.where(pos, scale_pos[self.task], scale_neg[self.task])
        U = np.asarray(self.T @ (self.X * (alpha * self.y)[:, None]))
        Pk = project_box_l1_columns(U, self.ls, self.lb)
        conj = np.divide(alpha * alpha, 4.0 * self.cw, out=np.zeros_like(alpha), where=self.cw > 0)
        return float(np.sum(alpha - conj)) - 0.5 * float(np.sum((U - Pk) ** 2))

    def lipschitz(self) -> float:
        worst = 0.0
        for i in range(self.r):
            m = self.task == i
            if not m.any():
                continue
            M = np.column_stack([np.sqrt(2.0) * self.X[m], np.ones(int(m.sum()))])
            worst = max(worst, 2.0 * float(self.cw[m].max()) * float(np.linalg.norm(M, 2)) ** 2)
        return 2.0 + worst


def dirty_svm_solve(
    X: F64,
    y: F64,
    task: NDArray[np.intp],
    n_tasks: int,
    C: float,
    lambda_s: float,
    lambda_b: float,
    sample_weight: F64 | None = None,
    tol: float = 1e-4,
    max_iter: int = 20000,
    check_every: int = 10,
) -> dict[str, Any]:
    """Solve the squared-hinge dirty SVM by FISTA with restart; stop on the relative duality gap.

    Args:
        X: (n, p) features.
        y: (n,) labels in {-1, +1}.
        task: (n,) task index in [0, n_tasks).
        n_tasks: r.
        C: loss weight.
        lambda_s: weight of ||S||_{1,1} (>= 0).
        lambda_b: weight of ||B||_{1,inf} (>= 0).
        sample_weight: (n,) per-sample loss weights (e.g. class balancing); None = 1.
        tol: relative duality gap at which to stop.
        max_iter: iteration cap.
        check_every: gap evaluation period (iterations).

    Returns:
        dict with S, B (r, p), b (r,), primal, dual, gap (relative), n_iter, converged.
    """
    n, p = X.shape
    w = np.ones(n) if sample_weight is None else np.asarray(sample_weight, dtype=np.float64)
    prob = _Problem(X, y, task, w, n_tasks, C, lambda_s, lambda_b)
    step = 1.0 / prob.lipschitz()
    S = np.zeros((n_tasks, p))
    B = np.zeros((n_tasks, p))
    b = np.zeros(n_tasks)
    zS, zB, zb = S.copy(), B.copy(), b.copy()
    t_k = 1.0
    primal = dual = gap = float("nan")
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        _, g, gb = prob.smooth(zS, zB, zb)
        vS = zS - step * g
        nS = np.sign(vS) * np.maximum(np.abs(vS) - step * lambda_s, 0.0)
        vB = zB - step * g
        nB = vB - project_l1_ball_columns(vB, step * lambda_b)
        nb = zb - step * gb
        # Adaptive (gradient-based) restart of the momentum (O'Donoghue & Candes 2015).
        restart = np.sum((zS - nS) * (nS - S)) + np.sum((zB - nB) * (nB - B)) + np.sum((zb - nb) * (nb - b)) > 0
        t_next = 1.0 if restart else 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t_k * t_k))
        beta = 0.0 if restart else (t_k - 1.0) / t_next
        zS, zB, zb = nS + beta * (nS - S), nB + beta * (nB - B), nb + beta * (nb - b)
        S, B, b, t_k = nS, nB, nb, t_next
        if it % check_every == 0 or it == max_iter:
            primal = prob.primal(S, B, b)
            dual = prob.dual(S, B, b)
            gap = (primal - dual) / max(1.0, abs(primal))
            if gap <= tol:
                converged = True
                break
    return {"S": S, "B": B, "b": b, "primal": primal, "dual": dual, "gap": gap, "n_iter": it, "converged": converged}


class SharedSparsitySVM(ClassifierMixin, BaseEstimator):
    """Per-task SVMs ``theta_i = S_i + B_i`` with shared (l1,inf) and own (l1,1) sparsity.

    Args:
        C: loss weight (per sample, as the paper's C).
        lambda_s: weight of ``||S||_{1,1}`` (task-own features).
        lambda_b: weight of ``||B||_{1,inf}`` (features shared across tasks).
        kernel: ``"linear"`` or ``"poly"`` (explicit degree-2 map of PCA-reduced features).
        poly_components: PCA dimensions before the degree-2 map.
        class_weight: None or ``"balanced"`` (per task: each class's weights sum to n_i / 2).
        voting: ``"zscore"`` or ``"majority"`` (see :mod:`placer_core.learning.svm`).
        tol: relative duality gap at termination.
        max_iter: FISTA iteration cap (a ConvergenceWarning if reached).
        random_state: seed of the PCA (randomised solver) in the poly map.

    Attributes:
        coef_: (r, p') task weights ``S + B`` in the transformed feature space.
        S_, B_: (r, p') the two parts; intercept_: (r,) biases.
        tasks_: (r,) task ids in row order. duality_gap_, objective_, dual_objective_,
        n_iter_, converged_: the solver's certificate.
    """

    def __init__(
        self,
        C: float = 1.0,
        lambda_s: float = 1.0,
        lambda_b: float = 1.0,
        kernel: Literal["linear", "poly"] = "linear",
        poly_components: int = 16,
        class_weight: str | None = None,
        voting: Literal["zscore", "majority"] = "zscore",
        tol: float = 1e-4,
        max_iter: int = 20000,
        random_state: int | None = None,
    ) -> None:
        self.C = C
        self.lambda_s = lambda_s
        self.lambda_b = lambda_b
        self.kernel = kernel
        self.poly_components = poly_components
        self.class_weight = class_weight
        self.voting = voting
        self.tol = tol
        self.max_iter = max_iter
        self.random_state = random_state

    def _transformer(self, p: int) -> Pipeline:
        if self.kernel == "linear":
            return make_pipeline(StandardScaler())
        if self.kernel == "poly":
            k = int(min(self.poly_components, p))
            return make_pipeline(
                StandardScaler(),
                PCA(n_components=k, random_state=self.random_state),
                PolynomialFeatures(degree=2, include_bias=False),
                StandardScaler(),
            )
        raise ValueError(f"SharedSparsitySVM: kernel must be 'linear' or 'poly', got {self.kernel!r}")

    def fit(self, X: Any, y: Any, tasks: ArrayLike | None = None) -> SharedSparsitySVM:
        """Fit all task models jointly.

        Args:
            X: (n, p) features.
            y: (n,) binary labels.
            tasks: (n,) task id per sample; None = one task.

        Returns:
            self.
        """
        X, y = validate_data(self, X, y)
        self.classes_ = _check_binary("SharedSparsitySVM", y)
        for name in ("C", "lambda_s", "lambda_b", "tol"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"SharedSparsitySVM: {name} must be >= 0, got {getattr(self, name)}")
        t = _tasks_or_single("SharedSparsitySVM", tasks, X.shape[0])
        self.tasks_, task_idx = np.unique(t, return_inverse=True)
        r = self.tasks_.size
        self.transformer_ = self._transformer(X.shape[1]).fit(X)
        Z = np.asarray(self.transformer_.transform(X), dtype=np.float64)
        ys = np.where(y == self.classes_[1], 1.0, -1.0)
        w = np.ones(Z.shape[0])
        if self.class_weight == "balanced":
            for i in range(r):
                m = task_idx == i
                for c in (-1.0, 1.0):
                    mc = m & (ys == c)
                    if mc.any():
                        w[mc] = m.sum() / (2.0 * mc.sum())
        elif self.class_weight is not None:
            raise ValueError(f"SharedSparsitySVM: class_weight must be None or 'balanced', got {self.class_weight!r}")
        res = dirty_svm_solve(Z, ys, task_idx, r, self.C, self.lambda_s, self.lambda_b, w, self.tol, self.max_iter)
        self.S_, self.B_, self.intercept_ = res["S"], res["B"], res["b"]
        self.coef_ = self.S_ + self.B_
        self.objective_, self.dual_objective_ = res["primal"], res["dual"]
        self.duality_gap_, self.n_iter_, self.converged_ = res["gap"], res["n_iter"], res["converged"]
        if not self.converged_:
            warnings.warn(
                f"SharedSparsitySVM: relative duality gap {self.duality_gap_:.2e} > tol {self.tol:.1e} "
                f"after {self.n_iter_} iterations",
                ConvergenceWarning,
                stacklevel=2,
            )
        d = Z @ self.coef_.T + self.intercept_
        stats = np.array([_score_stats(d[:, k]) for k in range(r)])
        self.mu_, self.sigma_ = stats[:, 0], stats[:, 1]
        return self

    def task_decisions(self, X: Any) -> F64:
        """(n, r) raw decision value of every task model."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        Z = np.asarray(self.transformer_.transform(X), dtype=np.float64)
        return Z @ self.coef_.T + self.intercept_

    def decision_function(self, X: Any, tasks: ArrayLike | None = None) -> F64:
        """(n,) voted scores; rows of seen tasks use their own model (standardised)."""
        d = self.task_decisions(X)
        out = vote(d, self.mu_, self.sigma_, self.voting)
        if tasks is not None:
            t = _tasks_or_single("SharedSparsitySVM", tasks, d.shape[0])
            for k, task in enumerate(self.tasks_):
                m = t == task
                out[m] = (d[m, k] - self.mu_[k]) / self.sigma_[k]
        return out

    def predict(self, X: Any) -> NDArray[Any]:
        """(n,) labels by majority of the task models' signs."""
        d = self.task_decisions(X)
        return self.classes_[((d > 0).mean(axis=1) > 0.5).astype(np.intp)]

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags
