"""placer_core: learning where and how to place objects from point clouds.

Knows no robot and no simulator: inputs are point clouds (numpy arrays) and labels.
"""
