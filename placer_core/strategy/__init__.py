"""Multi-object placing strategy: the paper's ILP over sampled placements, solved with PuLP."""

from placer_core.strategy.bench import (
    add_neighbour_conflicts,
    bench_strategy,
    prune_top_k,
    pruning_bound,
    random_instance,
    subset,
)
from placer_core.strategy.instance import (
    Assignment,
    Placement,
    StrategyInstance,
    check_assignment,
    combine_scores,
    objective_of,
    pile_bottoms,
)
from placer_core.strategy.solve import StrategyInfeasible, build_model, solve_ilp, solve_lp_round
from placer_core.strategy.special import matching_optimum, one_pile_optimum

__all__ = [
    "StrategyInstance",
    "Placement",
    "Assignment",
    "combine_scores",
    "check_assignment",
    "pile_bottoms",
    "objective_of",
    "solve_ilp",
    "solve_lp_round",
    "build_model",
    "StrategyInfeasible",
    "matching_optimum",
    "one_pile_optimum",
    "random_instance",
    "add_neighbour_conflicts",
    "subset",
    "prune_top_k",
    "pruning_bound",
    "bench_strategy",
]
