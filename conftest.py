"""pytest set-up for every path the suite collects (``tests/``, and ``notebooks/`` under nbmake), in every worker.

nbclient, which nbmake and the solution/course tests execute notebooks with, can hang on a cell that displays a
figure inside an ipywidgets ``Output`` (notebook 01's ε panel did, 3 runs in 10): :mod:`navlab.nbexec` says why
and what the patch below changes. The student release carries this file too, for its ``make test``.
"""

from navlab.nbexec import patch_output_widget_sync

patch_output_widget_sync()


def pytest_collection_modifyitems(session, config, items):
    """The test files that hold slow tests (``@pytest.mark.slow``: notebook runs, course builds, browsers) run
    first, each file's tests still together and in order (a module's fixtures are set up once).

    With ``make test``'s two workers (``--dist worksteal``) the long tests then start early, and the last ones to
    run are short: a 2-minute test collected last would otherwise leave one core idle at the end.
    """
    modules = {}
    for item in items:
        key = item.nodeid.split("::")[0]
        slow = item.get_closest_marker("slow") is not None
        modules[key] = modules.get(key, False) or slow
    order = {key: i for i, key in enumerate(modules)}
    items.sort(key=lambda it: (not modules[it.nodeid.split("::")[0]], order[it.nodeid.split("::")[0]]))
