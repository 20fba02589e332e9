"""Headless notebook execution (nbclient: nbmake, the book's MyST-NB, the tests) without a known hang.

nbclient mimics a front end for ipywidgets' ``Output`` widget: every output captured inside ``with out:`` is
appended to its own copy and *sent back to the kernel* on the shell channel (``OutputWidget.sync_state``, a
``comm_msg`` with the whole output list), while the client is waiting on that same channel for the cell's
``execute_reply``. When that send overlaps the reply's arrival, the reply is never picked up: the kernel is idle,
the client waits until the cell timeout. A figure displayed inside an ``Output`` makes the message large (a
1.1 MB PNG in base64) and the overlap likely.

Measured on the kit's 2-core machine (22 Dec 2026; nbclient 0.11.0, jupyter_client 8.10.0, pyzmq 27.3.0,
ipykernel 6.31.0, ipywidgets 8.1.9): a cell drawing a 12 x 3.8 in ``imshow`` figure into an ``Output`` hung
10 of 10 runs; notebook 01's ε panel (its first cell with a widget) 3 of 10, and it hung the CI run's
notebook-01 solution test and two hand runs that day. With :func:`patch_output_widget_sync` applied: 0 of 14.
It is not the kernel (it answers a second client at once, and ``JUPYTER_WIDGETS_ECHO=0`` does not help) and not
the zero-copy send (``Session.copy_threshold`` raised to 1 GB does not help); switching the send off does.

What the patch gives up: the kernel-side ``Output.outputs`` trait stays as the kernel set it. The executed
notebook is unchanged: nbclient writes the captured outputs into the saved widget state itself, beside the
send. A real front end (JupyterLab, the browser tests) never goes through nbclient and is not affected.

``jupyter nbconvert --execute`` and ``papermill`` run nbclient unpatched, and with no cell timeout (papermill's
default, or nbconvert's ``--ExecutePreprocessor.timeout=-1`` for a long run) a hung cell waits for ever:
:func:`execute_notebook` (``navlab notebook``) is the kit's way to run a notebook headless.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["patch_output_widget_sync", "execute_notebook"]


def _no_sync(self) -> None:  # noqa: ANN001 - replaces nbclient.output_widget.OutputWidget.sync_state
    """Keep the captured outputs on the client side (nbclient stores them in the widget state itself)."""


def patch_output_widget_sync() -> bool:
    """Stop nbclient's ``Output``-widget mimic from sending its outputs back to the kernel (module docstring).

    Idempotent; returns ``True`` when nbclient is installed and patched, ``False`` when it is not installed.
    Called by the repository's ``conftest.py`` (every pytest process: nbmake, the solution and course tests)
    and by ``book/conf.py`` (the book build's process)."""
    try:
        from nbclient.output_widget import OutputWidget
    except ImportError:  # nbclient is a test/book dependency, not the kit's
        return False
    OutputWidget.sync_state = _no_sync
    return True


def execute_notebook(path: str | Path, out: str | Path, budget: str | None = None,
                     cell_timeout: int | None = None, kernel_name: str = "python3") -> Path:
    """Run the notebook ``path`` top to bottom in a fresh kernel and write the executed copy to ``out``.

    ``budget`` (smoke | quick | full; default ``$NAVLAB_BUDGET``, else the notebook's own default) reaches the
    kernel as ``$NAVLAB_BUDGET``, which every chapter's parameters cell reads. The kernel's working directory is
    the notebook's folder (the notebooks' relative paths assume it). ``cell_timeout``: seconds per cell (``None``:
    none; a full-budget cell trains for hours). The patch above is applied first. On a cell error nothing is
    written and nbclient's ``CellExecutionError`` (the cell and its traceback) is raised. Returns ``out``.
    """
    import nbformat
    from nbclient import NotebookClient

    from navlab.budget import resolve_budget
    from navlab.fileio import atomic_write_text

    path, out = Path(path), Path(out)
    if not path.is_file():
        raise ValueError(f"no notebook at {path}")
    if out.resolve() == path.resolve():
        raise ValueError(f"--out {out} is the notebook itself: the committed notebooks stay without outputs")
    if cell_timeout is not None and cell_timeout <= 0:
        raise ValueError(f"cell_timeout must be a positive number of seconds or None, got {cell_timeout}")
    env_budget = resolve_budget(budget) if budget is not None else None  # an unknown budget fails here, first
    patch_output_widget_sync()
    nb = nbformat.read(str(path), as_version=4)
    env = {**os.environ, **({"NAVLAB_BUDGET": env_budget} if env_budget is not None else {})}
    NotebookClient(nb, timeout=cell_timeout, kernel_name=kernel_name,
                   resources={"metadata": {"path": str(path.resolve().parent)}}).execute(env=env)  # the kernel's env
    atomic_write_text(out, nbformat.writes(nb))
    return out
