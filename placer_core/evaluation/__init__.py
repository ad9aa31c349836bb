"""Offline experiments of the paper, as pure functions over clouds and labels (no pybullet)."""
