"""Algorithms: tabular TD control, classical planners, and Stable-Baselines3 extensions."""
