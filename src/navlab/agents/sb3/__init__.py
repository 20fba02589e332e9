"""Stable-Baselines3 extensions shared by the chapters: callbacks, replay buffers, feature
extractors and algorithm subclasses. Each lives in its own module (``callbacks``, ...) so that
importing one does not import the others."""
