"""Gradient-boosted trees: the one learner here that is not the paper's max-margin model.

Offered beside the SVMs where they were measured to do better on the same features (the
semantic preference theta_p: :class:`placer_core.multi.PreferenceModel` ``kernel="trees"`` and the
``trees_all`` column of :mod:`placer_core.evaluation.semantic`); one factory so both use the
same hyperparameters.
"""

from __future__ import annotations

from sklearn.ensemble import HistGradientBoostingClassifier


def boosted_trees(random_state: int | None = 0) -> HistGradientBoostingClassifier:
    """scikit-learn's histogram gradient boosting, classes balanced, 300 rounds (else its defaults).

    Its ``decision_function`` is the log-odds of the positive class.
    """
    return HistGradientBoostingClassifier(max_iter=300, class_weight="balanced", random_state=random_state)


__all__ = ["boosted_trees"]
