"""Every chapter notebook in a real browser at the smoke budget: JupyterLab + Debian's chromium.

For each ``notebooks/*.ipynb`` (found at collection, so new chapters are picked up): open it, run all
cells, wait for the kernel to go idle, and check that no cell shows an error and every code cell ran.
Then every widget panel (a container with the CSS class ``navlab-panel``, see CONTRIBUTING.md) is
driven like a student would: its first slider is moved (a panel without a slider gets another option
in its first drop-down), its first button is pressed if it has one, and the panel's figure must change
through the last of those steps. No error may appear anywhere, and JupyterLab's news pop-up must not
show (the kit's ``jupyter-config/`` turns it off). On failure a screenshot is saved under
``results/browser/`` and its path printed.
"""

from __future__ import annotations

import time

import pytest

from navlab_lab_driver import (REPO, count_panels, exercise_panel, new_page, panel_problem, run_all_cells,
                               screenshot, start_lab, toasts, wait_restored)

NOTEBOOKS = sorted(p.name for p in (REPO / "notebooks").glob("*.ipynb"))
# generous: a smoke notebook takes < 60 s under nbmake; the browser and a loaded 2-core machine add to it
RUN_ALL_TIMEOUT_S = 600
PANEL_TIMEOUT_S = 300


def test_notebooks_are_found():
    assert len(NOTEBOOKS) >= 3, f"expected the chapter notebooks under notebooks/, found {NOTEBOOKS}"


@pytest.mark.slow
@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[n.split(".")[0] for n in NOTEBOOKS])
def test_notebook_runs_and_panels_respond_in_browser(notebook, lab_server, lab_page):
    page, t0, log, bad_cell = lab_page, time.monotonic(), [], None
    try:
        run = run_all_cells(page, lab_server, notebook, timeout_s=RUN_ALL_TIMEOUT_S)
        log.append(f"opened in {run.open_s:.1f} s, ran all cells in {run.run_s:.1f} s ({run.run_all_result})")
        bad_cell = run.errors[0]["cell"] if run.errors else None
        assert not run.errors, f"{notebook}: cells show errors:\n" + "\n---\n".join(
            f"cell {e['cell']}: {e['text']}" for e in run.errors)
        assert not run.not_run, f"{notebook}: code cells {run.not_run} never ran ({run.run_all_result})"

        n_panels = count_panels(page, notebook)
        assert n_panels >= 1, (f"{notebook}: no widget panel found; each chapter notebook displays at least one "
                               "panel whose outer container has the CSS class 'navlab-panel' (CONTRIBUTING.md)")
        for i in range(n_panels):
            p = exercise_panel(page, notebook, i, timeout_s=PANEL_TIMEOUT_S)
            log.append(f"panel {i}: {p.moved}; pressed {p.pressed or '(no button)'}; images "
                       f"{p.before} -> {p.after_move} -> {p.after_press or '-'}; {p.seconds:.1f} s")
            problem = panel_problem(p, what=f"{notebook} panel")
            assert problem is None, problem

        errors = page.evaluate("p => window.__navlab.errors(p)", notebook)
        bad_cell = errors[0]["cell"] if errors else None
        assert not errors, f"{notebook}: errors after using the panels:\n" + "\n---\n".join(
            f"cell {e['cell']}: {e['text']}" for e in errors)
        news = [t for t in toasts(page) if "news" in t.lower()]
        assert not news, f"JupyterLab's news pop-up is showing: {news}"
    except BaseException as err:
        shot = screenshot(page, notebook.split(".")[0], notebook=notebook, cell=bad_cell)
        print(f"[browser] {notebook} FAILED; screenshot: {shot}")
        print("[browser] " + "\n[browser] ".join(log))
        print(f"[browser] server log tail:\n{lab_server.log_tail(40)}")
        if isinstance(err, AssertionError):
            raise AssertionError(f"{err}\nscreenshot: {shot}") from None
        raise
    finally:
        lab_server.shutdown_kernels()
    print(f"[browser] {notebook}: {time.monotonic() - t0:.1f} s in all; " + "; ".join(log))


# --- the checks above, shown to reject what they must -------------------------------------------

SELFTEST_SOURCE = """
import ipywidgets as W
import matplotlib.pyplot as plt
from IPython.display import display


def make_panel(kind):
    slider = W.FloatSlider(value=1, min=0, max=5, step=1, description="a")
    button = W.Button(description="go")
    out = W.Output()

    def draw(a):
        with out:
            out.clear_output(wait=True)
            fig, ax = plt.subplots(figsize=(2, 2))
            ax.plot([0, 1], [0, a])
            display(fig)
            plt.close(fig)

    def on_click(_):
        with out:
            if kind == "broken":
                raise RuntimeError("the callback broke")
            if kind == "live":
                draw(slider.value + 10)

    if kind == "live":
        slider.observe(lambda change: draw(change["new"]), names="value")
    button.on_click(on_click)
    draw(slider.value)
    return W.VBox([slider, button, out]).add_class("navlab-panel")


for kind in ("dead", "broken", "live"):
    display(make_panel(kind))
"""


@pytest.mark.slow
def test_driver_rejects_a_dead_panel_and_a_failing_callback(lab_server, lab_page):
    """A panel whose button changes nothing, and one whose callback raises, must both be caught; a
    working panel must pass."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(SELFTEST_SOURCE)]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}
    nbformat.write(nb, lab_server.root / "zz_driver_selftest.ipynb")
    try:
        run = run_all_cells(lab_page, lab_server, "zz_driver_selftest.ipynb", timeout_s=180)
        assert not run.errors and not run.not_run, run
        assert count_panels(lab_page, "zz_driver_selftest.ipynb") == 3
        dead, broken, live = (exercise_panel(lab_page, "zz_driver_selftest.ipynb", i, timeout_s=60,
                                                       change_wait_s=2) for i in range(3))
        assert "did not change when 'go' was pressed" in (panel_problem(dead) or "")
        errors = lab_page.evaluate("p => window.__navlab.errors(p)", "zz_driver_selftest.ipynb")
        assert any("the callback broke" in e["text"] for e in errors), errors
        assert panel_problem(live) is None, live
        assert live.before != live.after_move != live.after_press
    except BaseException:
        print(f"[browser] self-test failed; screenshot: {screenshot(lab_page, 'driver-selftest')}")
        raise
    finally:
        lab_server.shutdown_kernels()
        (lab_server.root / "zz_driver_selftest.ipynb").unlink()


@pytest.mark.slow
def test_news_popup_is_off_with_the_kits_config(lab_server, lab_page, chromium_browser, tmp_path):
    """``make lab``'s config (jupyter-config/) keeps JupyterLab's "official Jupyter news" pop-up away;
    without it the same server shows the pop-up (so the check can fail)."""
    def news_toast(page, server, wait_s):
        page.goto(f"{server.url}lab?token={server.token}", wait_until="domcontentloaded", timeout=120_000)
        wait_restored(page)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            found = [t for t in toasts(page) if "jupyter news" in t.lower()]
            if found:
                return found
            time.sleep(0.5)
        return []

    (tmp_path / "root").mkdir()
    plain = start_lab(tmp_path / "root", tmp_path / "home", kit_config=False)
    page = new_page(chromium_browser)
    try:
        t0 = time.monotonic()
        shown = news_toast(page, plain, wait_s=60)
        delay = time.monotonic() - t0
        assert shown, "control: without the kit's config JupyterLab should ask about news (did JupyterLab change?)"
        print(f"[browser] control: the news pop-up showed {delay:.1f} s after opening /lab")
        t0 = time.monotonic()
        # watch at least twice as long as the control needed to show it
        assert not news_toast(lab_page, lab_server, wait_s=max(5.0, delay)), \
            "the news pop-up shows despite jupyter-config/"
        print(f"[browser] news pop-up: shown without the kit's config ({shown[0][:60]!r}), absent with it "
              f"({time.monotonic() - t0:.1f} s watched)")
    finally:
        page.context.close()
        plain.stop()
