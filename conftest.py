"""pytest set-up for every path the suite collects (``tests/``, and ``notebooks/`` under nbmake), in every worker.

nbclient, which nbmake and the solution/course tests execute notebooks with, can hang on a cell that displays a
figure inside an ipywidgets ``Output`` (notebook 01's ε panel did, 3 runs in 10): :mod:`navlab.nbexec` says why
and what the patch below changes. The student release carries this file too, for its ``make test``.
"""

from navlab.nbexec import patch_output_widget_sync

patch_output_widget_sync()
