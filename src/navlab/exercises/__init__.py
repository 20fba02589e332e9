"""Checks for the notebooks' exercises. Each check returns a message and raises AssertionError on a
wrong answer; an exercise left as the template (returning ``None``) is reported as not attempted."""
