"""pybullet backend. Only the composition root (the CLI) and tests import this package."""
