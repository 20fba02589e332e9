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
"""

from __future__ import annotations

__all__ = ["patch_output_widget_sync"]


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
