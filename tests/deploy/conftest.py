"""Fixtures for the course-hub test: the pieces it needs, the student release in a local git repository,
one real JupyterHub and one chromium, each once per test module and pytest worker (free ports, so
``pytest -n 2`` never clashes; only the worker that runs the hub test starts them).

Without a piece (chromium, playwright, configurable-http-proxy, node, git, jupyterhub, nbgitpuller) the hub
test is skipped with a message saying how to install it; under ``CI=true`` that is a failure instead.
"""

from __future__ import annotations

import pytest

from hub_driver import CHROMIUM, hub_missing_reason, in_ci, make_course_repo, start_hub


@pytest.fixture(scope="module")
def hub_pieces() -> None:
    reason = hub_missing_reason()
    if reason:
        if in_ci():
            pytest.fail(f"CI=true and the course-hub test cannot run: {reason}", pytrace=False)
        pytest.skip(f"course-hub test skipped: {reason}")


@pytest.fixture(scope="module")
def course_repo(tmp_path_factory, hub_pieces):
    """The student release (no assignments: ~15 s instead of ~2 min), committed into a bare repository."""
    return make_course_repo(tmp_path_factory.mktemp("course-git"))


@pytest.fixture(scope="module")
def hub(tmp_path_factory, hub_pieces):
    """A real JupyterHub (deploy/jupyterhub/jupyterhub_config.py, test mode, smoke budget) on a free loopback
    port. Stopped afterwards with every server and kernel it started; a process that outlived the hub's own
    shutdown is reported as an error of this fixture."""
    hub = start_hub(tmp_path_factory.mktemp("hub"))
    try:
        yield hub
    finally:
        killed = hub.stop()
        leftovers = hub._leftovers()
        if leftovers:
            pytest.fail(f"processes of the hub still alive after stopping it: {[p.pid for p in leftovers]}")
        if killed:
            print(f"[hub] had to kill {len(killed)} process(es) the hub left behind: {killed}")


@pytest.fixture(scope="module")
def chromium(hub_pieces):
    """Debian's chromium driven by Playwright (never a downloaded browser build)."""
    from navlab_lab_driver import launch_chromium

    with launch_chromium() as browser:
        yield browser
