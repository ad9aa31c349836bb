"""Single-object placement learning: SVM learners, baselines, metrics and learning scenarios."""

from placer_core.learning.baselines import chance_scores, flat_upright_scores, lowest_point_scores
from placer_core.learning.metrics import auc, evaluate_tasks, mean_metrics, precision_at_k, r0, task_metrics
from placer_core.learning.scenarios import SCENARIOS, Fold, ScenarioSplit, scenario_folds
from placer_core.learning.shared_sparsity import SharedSparsitySVM, dirty_svm_solve
from placer_core.learning.svm import IndependentSVMs, PlacementSVM, vote

__all__ = [
    "PlacementSVM",
    "IndependentSVMs",
    "SharedSparsitySVM",
    "dirty_svm_solve",
    "vote",
    "chance_scores",
    "flat_upright_scores",
    "lowest_point_scores",
    "r0",
    "precision_at_k",
    "auc",
    "task_metrics",
    "evaluate_tasks",
    "mean_metrics",
    "SCENARIOS",
    "Fold",
    "ScenarioSplit",
    "scenario_folds",
]
