"""Max-margin placement learners: the joint SVM and independent per-task SVMs with voting.

Both follow scikit-learn conventions (parameters stored by ``__init__``, ``fit`` returns
``self``, learned attributes end in ``_``) and take an optional ``tasks`` array in ``fit`` (and
``decision_function``) naming each sample's task (object-area pair).

Voting (the paper: "different models vote to determine the best placement"). With task models
``d_k``, ``k = 1..K``, each model's raw decision value is standardised with statistics fixed at
fit time, ``z_k(x) = (d_k(x) - mu_k) / sigma_k``, where ``mu_k`` and ``sigma_k`` are the mean and
standard deviation of ``d_k`` over *all* training samples (every task's). Then

- ``voting="zscore"`` (default): score = ``mean_k z_k(x)``;
- ``voting="majority"``: score = fraction of models with ``d_k(x) > 0``, ties broken by
  ``1e-3 * mean_k z_k(x) / (1 + |mean_k z_k(x)|)`` (so it never crosses a vote level).

Standardising makes models trained on differently scaled tasks comparable; using training
statistics (not the test batch) keeps ``decision_function`` row-wise (a sample's score does not
depend on the other test samples). When ``decision_function`` gets ``tasks`` and a row's task was
seen in training, that row is scored by its own task's model only (SESO); unseen tasks vote.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, LinearSVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["PlacementSVM", "IndependentSVMs", "vote"]

Kernel = Literal["linear", "poly"]
Voting = Literal["zscore", "majority"]


def _check_binary(name: str, y: NDArray[Any]) -> NDArray[Any]:
    check_classification_targets(y)
    classes = np.unique(y)
    if classes.size != 2:
        raise ValueError(
            f"{name}: Only binary classification is supported. y must hold exactly 2 classes "
            f"(good / bad placement), got {classes.size} class(es)"
        )
    return classes


def _tasks_or_single(name: str, tasks: ArrayLike | None, n: int) -> NDArray[Any]:
    if tasks is None:
        return np.zeros(n, dtype=np.int64)
    t = np.asarray(tasks).ravel()
    if t.size != n:
        raise ValueError(f"{name}: tasks has {t.size} entries, expected one per sample ({n})")
    return t


def vote(
    decisions: NDArray[np.float64], mu: NDArray[np.float64], sigma: NDArray[np.float64], voting: str
) -> NDArray[np.float64]:
    """Combine per-model decision values into one score per sample (see module docstring).

    Args:
        decisions: (n, K) raw decision values of the K task models.
        mu: (K,) training means of the models' decision values.
        sigma: (K,) training standard deviations (> 0).
        voting: ``"zscore"`` or ``"majority"``.

    Returns:
        (n,) scores, higher = better placement.
    """
    z = (decisions - mu) / sigma
    zmean = z.mean(axis=1)
    if voting == "zscore":
        return zmean
    if voting == "majority":
        return (decisions > 0).mean(axis=1) + 1e-3 * zmean / (1.0 + np.abs(zmean)) / decisions.shape[1]
    raise ValueError(f"vote: voting must be 'zscore' or 'majority', got {voting!r}")


def _score_stats(d: NDArray[np.float64]) -> tuple[float, float]:
    sd = float(d.std())
    return float(d.mean()), sd if sd > 1e-12 else 1.0


class PlacementSVM(ClassifierMixin, BaseEstimator):
    """Joint soft-margin SVM (one model for all tasks): StandardScaler + LinearSVC or poly SVC.

    Args:
        kernel: ``"linear"`` (LinearSVC, squared hinge, its default) or ``"poly"``
            (SVC with a degree-2 polynomial kernel, ``coef0=1`` so it keeps the linear terms).
        C: soft-margin penalty (the paper's C).
        class_weight: None or ``"balanced"`` (reweights classes inversely to their frequency).
        max_iter: iteration cap of the solver.
        random_state: seed of LinearSVC's coordinate descent / SVC's internals.
    """

    def __init__(
        self,
        kernel: Kernel = "linear",
        C: float = 1.0,
        class_weight: str | None = None,
        max_iter: int = 20000,
        random_state: int | None = None,
    ) -> None:
        self.kernel = kernel
        self.C = C
        self.class_weight = class_weight
        self.max_iter = max_iter
        self.random_state = random_state

    def _make(self) -> Pipeline:
        if self.kernel == "linear":
            svm: Any = LinearSVC(
                C=self.C, class_weight=self.class_weight, max_iter=self.max_iter, random_state=self.random_state
            )
        elif self.kernel == "poly":
            svm = SVC(
                kernel="poly",
                degree=2,
                coef0=1.0,
                gamma="scale",
                C=self.C,
                class_weight=self.class_weight,
                max_iter=-1,
                random_state=self.random_state,
            )
        else:
            raise ValueError(f"PlacementSVM: kernel must be 'linear' or 'poly', got {self.kernel!r}")
        return make_pipeline(StandardScaler(), svm)

    def fit(self, X: Any, y: Any, tasks: ArrayLike | None = None) -> PlacementSVM:
        """Fit one model on all samples (``tasks`` is accepted and ignored: a joint model).

        Args:
            X: (n, p) features.
            y: (n,) binary labels (e.g. {-1, 1}); the larger label is the positive class.
            tasks: (n,) task ids, unused.

        Returns:
            self.
        """
        X, y = validate_data(self, X, y)
        self.classes_ = _check_binary("PlacementSVM", y)
        _tasks_or_single("PlacementSVM", tasks, X.shape[0])
        self.pipeline_ = self._make().fit(X, y)
        self.n_iter_ = int(np.max(self.pipeline_[-1].n_iter_))
        return self

    def decision_function(self, X: Any, tasks: ArrayLike | None = None) -> NDArray[np.float64]:
        """(n,) signed distances to the hyperplane; > 0 means the positive class."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return np.asarray(self.pipeline_.decision_function(X), dtype=np.float64)

    def predict(self, X: Any) -> NDArray[Any]:
        """(n,) predicted labels."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(np.intp)]

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags


class IndependentSVMs(ClassifierMixin, BaseEstimator):
    """One :class:`PlacementSVM` per task; at test time the task models vote.

    Tasks whose training samples hold a single class cannot train an SVM and are skipped
    (listed in ``skipped_tasks_``); at least one task must have both classes.

    Args:
        kernel, C, class_weight, max_iter, random_state: as :class:`PlacementSVM`.
        voting: ``"zscore"`` or ``"majority"`` (module docstring).
    """

    def __init__(
        self,
        kernel: Kernel = "linear",
        C: float = 1.0,
        class_weight: str | None = None,
        voting: Voting = "zscore",
        max_iter: int = 20000,
        random_state: int | None = None,
    ) -> None:
        self.kernel = kernel
        self.C = C
        self.class_weight = class_weight
        self.voting = voting
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X: Any, y: Any, tasks: ArrayLike | None = None) -> IndependentSVMs:
        """Fit one model per task.

        Args:
            X: (n, p) features.
            y: (n,) binary labels.
            tasks: (n,) task id per sample; None = a single task (then this is the joint SVM).

        Returns:
            self.
        """
        X, y = validate_data(self, X, y)
        self.classes_ = _check_binary("IndependentSVMs", y)
        t = _tasks_or_single("IndependentSVMs", tasks, X.shape[0])
        base = PlacementSVM(self.kernel, self.C, self.class_weight, self.max_iter, self.random_state)
        tasks_u = np.unique(t)
        models, kept, skipped = [], [], []
        for task in tasks_u:
            m = t == task
            if np.unique(y[m]).size < 2:
                skipped.append(task)
                continue
            est = clone(base)
            # Map to the global classes so every model's positive side is classes_[1].
            models.append(est.fit(X[m], np.where(y[m] == self.classes_[1], 1, -1)))
            kept.append(task)
        if not models:
            raise ValueError("IndependentSVMs: no task has both classes in y; cannot train any model")
        self.models_ = models
        self.tasks_ = np.asarray(kept)
        self.skipped_tasks_ = np.asarray(skipped)
        d = np.column_stack([mdl.decision_function(X) for mdl in models])
        stats = np.array([_score_stats(d[:, k]) for k in range(d.shape[1])])
        self.mu_, self.sigma_ = stats[:, 0], stats[:, 1]
        return self

    def decision_function(self, X: Any, tasks: ArrayLike | None = None) -> NDArray[np.float64]:
        """(n,) voted scores; rows of seen tasks use their own model (see module docstring)."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        d = np.column_stack([mdl.decision_function(X) for mdl in self.models_])
        out = vote(d, self.mu_, self.sigma_, self.voting)
        if tasks is not None:
            t = _tasks_or_single("IndependentSVMs", tasks, X.shape[0])
            for k, task in enumerate(self.tasks_):
                m = t == task
                out[m] = (d[m, k] - self.mu_[k]) / self.sigma_[k]
        return out

    def predict(self, X: Any) -> NDArray[Any]:
        """(n,) labels by majority of the task models' signs (ties to the negative class)."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        d = np.column_stack([mdl.decision_function(X) for mdl in self.models_])
        return self.classes_[((d > 0).mean(axis=1) > 0.5).astype(np.intp)]

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags
