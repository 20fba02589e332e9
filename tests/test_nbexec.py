"""navlab.nbexec: a figure displayed inside an ipywidgets ``Output`` executes headless, and its outputs are kept.

Unpatched, the notebook below hung nbclient 10 runs in 10 on the kit's 2-core machine (22 Dec 2026, versions in
``navlab.nbexec``); patched, 0 in 14 with it and notebook 01's ε panel. A hung cell waits out its whole timeout
and then goes on as if nothing happened (the reply was there all along), so the symptom is time: nbmake's 300 s
per hang, the solution tests' 1 200 s. This suite runs patched (the repository's ``conftest.py``): the test holds
that the notebook finishes well inside one cell timeout, and that what the widget captured still reaches the
executed notebook's widget state, which the patch must not lose. Run unpatched (``pytest --noconftest``), it
failed 2 of 3 runs here (92 and 93 s: the 90 s timeout waited out) and passed once (2.5 s).
"""

from __future__ import annotations

import nbformat
import pytest

from navlab.nbexec import patch_output_widget_sync

BIG_FIGURE_IN_OUTPUT = """\
import ipywidgets as W, matplotlib.pyplot as plt, numpy as np
from IPython.display import display
out = W.Output()
with out:
    out.clear_output(wait=True)
    fig = plt.figure(figsize=(12, 3.8))
    plt.imshow(np.random.default_rng(0).random((300, 900)))
    display(fig)
    plt.close(fig)
    print("drawn")
W.VBox([W.FloatSlider(), out])
"""


def test_patch_is_applied_in_this_process_and_is_idempotent():
    from nbclient.output_widget import OutputWidget

    from navlab import nbexec

    assert patch_output_widget_sync() is True and patch_output_widget_sync() is True
    assert OutputWidget.sync_state is nbexec._no_sync


#: nbclient's per-cell timeout here; unpatched, the widget cell waits all of it (normally it takes 1-3 s)
CELL_TIMEOUT = 90


@pytest.mark.timeout(4 * CELL_TIMEOUT)
def test_a_figure_inside_an_output_widget_executes_and_stays_in_the_widget_state():
    import time

    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell("%matplotlib inline"), nbformat.v4.new_code_cell(BIG_FIGURE_IN_OUTPUT),
                nbformat.v4.new_code_cell("1 + 1")]
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3")
    t0 = time.monotonic()
    try:
        client.execute()
    except CellTimeoutError as e:
        pytest.fail(f"a cell timed out although nbclient's Output mimic is patched: {e}")
    took = time.monotonic() - t0  # kernel start-up included
    assert took < CELL_TIMEOUT / 2, f"{took:.0f} s: a cell waited out its timeout (the hang navlab.nbexec describes)"
    assert nb.cells[2].outputs[0]["data"]["text/plain"] == "2"
    captured = [s["outputs"] for s in client.widget_state.values() if s.get("outputs")]
    assert len(captured) == 1, client.widget_state.keys()
    kinds = [o["output_type"] for o in captured[0]]
    assert "display_data" in kinds and "image/png" in captured[0][kinds.index("display_data")]["data"]
    assert any(o.get("text", "").strip() == "drawn" for o in captured[0] if o["output_type"] == "stream")


def _notebook(folder, *sources):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(s) for s in sources]
    path = folder / "nb.ipynb"
    nbformat.write(nb, path)
    return path


def test_execute_notebook_passes_the_budget_runs_in_the_notebooks_folder_and_writes_the_copy(tmp_path, monkeypatch):
    from navlab.cli import main
    from navlab.nbexec import execute_notebook

    monkeypatch.setenv("NAVLAB_BUDGET", "quick")
    (tmp_path / "book").mkdir()
    path = _notebook(tmp_path / "book", "import os\nprint(os.environ['NAVLAB_BUDGET'], os.path.basename(os.getcwd()))")
    out = execute_notebook(path, tmp_path / "out.ipynb", budget="smoke")
    assert nbformat.read(out, as_version=4).cells[0].outputs[0]["text"].split() == ["smoke", "book"]
    assert nbformat.read(path, as_version=4).cells[0].outputs == []  # the notebook itself is untouched
    assert main(["notebook", str(path), "--out", str(tmp_path / "cli.ipynb")]) == 0  # $NAVLAB_BUDGET: quick
    assert "quick" in nbformat.read(tmp_path / "cli.ipynb", as_version=4).cells[0].outputs[0]["text"]


def test_execute_notebook_refuses_bad_input_and_writes_nothing_on_a_cell_error(tmp_path, capsys):
    from nbclient.exceptions import CellExecutionError

    from navlab.budget import BudgetError
    from navlab.cli import main
    from navlab.nbexec import execute_notebook

    path = _notebook(tmp_path, "x = 1", "raise RuntimeError('the third cell never runs')", "x = 3")
    with pytest.raises(BudgetError):
        execute_notebook(path, tmp_path / "out.ipynb", budget="huge")
    with pytest.raises(ValueError, match="the notebook itself"):
        execute_notebook(path, path)
    with pytest.raises(ValueError, match="no notebook"):
        execute_notebook(tmp_path / "missing.ipynb", tmp_path / "out.ipynb")
    with pytest.raises(CellExecutionError, match="the third cell never runs"):
        execute_notebook(path, tmp_path / "out.ipynb", budget="smoke")
    assert not (tmp_path / "out.ipynb").exists()
    assert main(["notebook", str(path), "--out", str(tmp_path / "out.ipynb"), "--budget", "smoke"]) == 2
    assert "failed; nothing written" in capsys.readouterr().err and not (tmp_path / "out.ipynb").exists()
