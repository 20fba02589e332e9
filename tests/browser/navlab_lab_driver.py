"""Drive a real JupyterLab in Debian's chromium through Playwright (used by ``tests/browser/``).

Three pieces, each usable alone:

- :func:`start_lab` / :class:`LabServer`: a JupyterLab server on a free port, with a token the test
  knows, a private config/runtime/settings/workspace folder (nothing of the user's ``~/.jupyter`` is
  read or written), the kit's ``jupyter-config/`` on ``JUPYTER_CONFIG_PATH`` exactly as ``make lab``
  uses it, and ``NAVLAB_BUDGET=smoke`` in the kernel's environment.
- :func:`run_all_cells`: open a notebook, wait for its kernel, run every cell, wait until the kernel is
  idle again, and list the error outputs and the code cells that never ran.
- :func:`exercise_panel`: the panel convention of CONTRIBUTING.md ("Widget panels in the browser"):
  each panel's outermost container carries the CSS class ``navlab-panel``; the test moves the panel's
  first slider (or, if it has none, picks another option in its first drop-down/list), then presses its
  first button if it has one, and records the panel's images after each step.

Everything here waits generously (CI has 2 cores) and never downloads a browser.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: The kit's Jupyter configuration (announcements/news pop-up off); ``make lab`` puts it on
#: ``JUPYTER_CONFIG_PATH`` and so does :func:`start_lab`.
KIT_JUPYTER_CONFIG = REPO / "jupyter-config"
#: Debian's chromium; override with ``$NAVLAB_CHROMIUM``. Never a Playwright-downloaded build.
CHROMIUM = Path(os.environ.get("NAVLAB_CHROMIUM", "/usr/bin/chromium"))
PANEL_CLASS = "navlab-panel"
#: where failure screenshots go (``results/`` is git-ignored)
SCREENSHOT_DIR = REPO / "results" / "browser"
INSTALL_HINT = ("install Debian's chromium to run them: `sudo apt-get update && sudo apt-get install -y chromium` "
                "(the tests drive /usr/bin/chromium through the pip package playwright; set NAVLAB_CHROMIUM "
                "to use another chromium binary; no Playwright browser download is needed)")


def in_ci() -> bool:
    """True when ``$CI`` says so (``true``/``1``/``yes``): a missing browser is then a failure."""
    return os.environ.get("CI", "").strip().lower() in {"1", "true", "yes"}


def browser_missing_reason() -> str | None:
    """Why the browser tests cannot run here, or ``None`` when chromium and playwright are present."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the pip package playwright is not installed (make setup-test installs it); " + INSTALL_HINT
    if not (CHROMIUM.is_file() and os.access(CHROMIUM, os.X_OK)):
        return f"no chromium at {CHROMIUM}; " + INSTALL_HINT
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class LabServer:
    """A running JupyterLab. ``url`` ends in ``/``; ``root`` is the folder it serves."""

    proc: subprocess.Popen
    url: str
    token: str
    root: Path
    home: Path
    log_path: Path

    def get(self, path: str, timeout: float = 30.0) -> tuple[int, str]:
        """``GET`` a server path with the token; returns ``(status, body)``."""
        req = urllib.request.Request(self.url + path.lstrip("/"), headers={"Authorization": f"token {self.token}"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:  # noqa: S310 - localhost only
                return resp.status, resp.read().decode("utf-8", "replace")
        except urllib.error.HTTPError as err:
            return err.code, err.read().decode("utf-8", "replace")

    def request(self, method: str, path: str, timeout: float = 30.0) -> int:
        req = urllib.request.Request(self.url + path.lstrip("/"), method=method,
                                     headers={"Authorization": f"token {self.token}"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:  # noqa: S310 - localhost only
                return resp.status
        except urllib.error.HTTPError as err:
            return err.code

    def page_config(self) -> dict:
        """The ``jupyter-config-data`` JSON that the ``/lab`` page hands to the front end."""
        import re

        status, body = self.get("lab")
        if status != 200:
            raise RuntimeError(f"GET /lab answered {status}")
        m = re.search(r'<script id="jupyter-config-data" type="application/json">(.*?)</script>', body, re.S)
        if not m:
            raise RuntimeError("the /lab page carries no jupyter-config-data script")
        return json.loads(m.group(1))

    def shutdown_kernels(self) -> None:
        """Shut down every kernel (each test's notebook gets a fresh one)."""
        status, body = self.get("api/kernels")
        if status == 200:
            for k in json.loads(body):
                self.request("DELETE", f"api/kernels/{k['id']}")

    def log_tail(self, n: int = 60) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return "(no server log)"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)  # jupyter server shuts its kernels down on SIGTERM
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


def lab_env(home: Path, kit_config: bool = True) -> dict[str, str]:
    """The server's environment: private Jupyter folders, the kit's config, the smoke budget."""
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)  # the test process uses Agg; the kernel must use the notebook (inline) backend
    env.pop("JUPYTER_CONFIG_PATH", None)
    env.update({
        "NAVLAB_BUDGET": "smoke",
        "JUPYTER_CONFIG_DIR": str(home / "config"),
        "JUPYTER_RUNTIME_DIR": str(home / "runtime"),
        "JUPYTER_DATA_DIR": str(home / "data"),
        "JUPYTERLAB_SETTINGS_DIR": str(home / "settings"),
        "JUPYTERLAB_WORKSPACES_DIR": str(home / "workspaces"),
        "IPYTHONDIR": str(home / "ipython"),
        "OMP_NUM_THREADS": "1",
        "PYTHONUNBUFFERED": "1",
    })
    if kit_config:
        env["JUPYTER_CONFIG_PATH"] = str(KIT_JUPYTER_CONFIG)
    return env


def start_lab(root: Path, home: Path, *, kit_config: bool = True, timeout: float = 180.0) -> LabServer:
    """Start ``python -m jupyterlab`` serving ``root``; wait until ``/api/status`` answers.

    ``home`` holds the server's private Jupyter folders and its log. The port is free when picked and
    the real one is read from the server's runtime file, so parallel workers (``pytest -n 2``) never
    clash. Raises ``RuntimeError`` with the log's tail when the server does not come up.
    """
    home.mkdir(parents=True, exist_ok=True)
    token = secrets.token_hex(16)
    port = _free_port()
    cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1", f"--port={port}",
           "--ServerApp.port_retries=50", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
           "--LabApp.expose_app_in_browser=True"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-root")
    log_path = home / "jupyterlab.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(cmd, cwd=root, env=lab_env(home, kit_config), stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
    server = LabServer(proc, "", token, root, home, log_path)
    runtime = home / "runtime" / f"jpserver-{proc.pid}.json"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"JupyterLab exited with {proc.returncode}:\n{server.log_tail()}")
        if runtime.is_file():
            try:
                info = json.loads(runtime.read_text())
                server.url = f"http://127.0.0.1:{info['port']}{info.get('base_url', '/')}"
                if server.get("api/status", timeout=5)[0] == 200:
                    return server
            except (ValueError, KeyError, OSError):
                pass
        time.sleep(0.5)
    server.stop()
    raise RuntimeError(f"JupyterLab did not answer within {timeout:.0f} s:\n{server.log_tail()}")


def copy_notebooks(src: Path, dst: Path) -> list[Path]:
    """Copy ``src/*.ipynb`` into ``dst`` (the committed notebooks stay free of outputs)."""
    dst.mkdir(parents=True, exist_ok=True)
    out = []
    for nb in sorted(src.glob("*.ipynb")):
        shutil.copy2(nb, dst / nb.name)
        out.append(dst / nb.name)
    return out


# --- the page side -------------------------------------------------------------------------------

# window.__navlab: small helpers evaluated in the page; `jupyterapp` is exposed by
# --LabApp.expose_app_in_browser=True (the same switch JupyterLab's own galata tests use).
_PAGE_HELPERS = r"""
window.__navlab = {
  notebook(path) {
    const app = window.jupyterapp;
    if (!app || !app.shell) return null;
    for (const w of app.shell.widgets('main')) {
      if (w.context && w.context.path === path && w.content && w.content.widgets) return w;
    }
    return null;
  },
  kernelIdle(path) {
    const nb = this.notebook(path);
    if (!nb || !nb.sessionContext || !nb.sessionContext.isReady) return false;
    const k = nb.sessionContext.session && nb.sessionContext.session.kernel;
    if (!k || k.status !== 'idle') return false;
    // a queued or running cell shows '*' in its prompt
    return !nb.content.widgets.some(c => c.model.type === 'code' && c.promptNode &&
                                         (c.promptNode.textContent || '').includes('*'));
  },
  errors(path) {
    // error outputs of the cells (from the model), and any traceback shown in the page, e.g. one a widget
    // callback printed into its panel's Output (JupyterLab renders both as stderr text)
    const nb = this.notebook(path);
    const found = [];
    const strip = t => t.replace(/\u001b\[[0-9;]*m/g, '');
    nb.content.widgets.forEach((c, i) => {
      if (c.model.type === 'code') {
        c.model.outputs.toJSON().filter(o => o.output_type === 'error').forEach(o =>
          found.push({cell: i, text: strip(o.ename + ': ' + o.evalue) + '\n' + strip((o.traceback || []).join('\n')).slice(-1500)}));
      }
      c.node.querySelectorAll('.jp-OutputArea-output').forEach(e => {
        const t = e.textContent || '';
        if (t.includes('Error displaying widget') || t.includes('Error rendering output'))
          found.push({cell: i, text: t.slice(0, 1500)});
      });
      // a widget's Output (class widget-output) holds what its callbacks printed, tracebacks included
      c.node.querySelectorAll('.widget-output [data-mime-type="application/vnd.jupyter.stderr"]').forEach(e => {
        const t = e.textContent || '';
        if (t.includes('Traceback (most recent call last)')) found.push({cell: i, text: t.slice(-1500)});
      });
    });
    return found;
  },
  notRun(path) {
    const nb = this.notebook(path);
    const out = [];
    nb.content.widgets.forEach((c, i) => {
      if (c.model.type === 'code' && c.model.sharedModel.getSource().trim() && c.model.executionCount == null)
        out.push(i);
    });
    return out;
  },
  busy: {},
  watch(path) {
    // count the kernel's busy phases: every widget message the kernel handles makes one
    const nb = this.notebook(path);
    if (nb.__navlabWatched) return;
    nb.__navlabWatched = true;
    this.busy[path] = 0;
    nb.sessionContext.statusChanged.connect((_, status) => { if (status === 'busy') this.busy[path] += 1; });
  },
  busyCount(path) { return this.busy[path] || 0; },
  panels(path) {
    const nb = this.notebook(path);
    return Array.from(nb.node.querySelectorAll('.%(cls)s')).filter(p => !p.parentElement.closest('.%(cls)s'));
  },
  images(path, i) {
    const p = this.panels(path)[i];
    return p ? Array.from(p.querySelectorAll('img')).map(img => img.getAttribute('src') || '') : [];
  },
};
""" % {"cls": PANEL_CLASS}


@contextlib.contextmanager
def launch_chromium():
    """Debian's chromium driven by Playwright (never a downloaded browser build), closed on exit."""
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                 args=["--disable-dev-shm-usage", "--disable-gpu"])
    try:
        yield browser
    finally:
        browser.close()
        pw.stop()


def new_page(browser, viewport=(1400, 1000)):
    """A fresh browser context and page with the helpers installed."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    context.add_init_script(_PAGE_HELPERS)
    page = context.new_page()
    page.set_default_timeout(60_000)
    return page


def _digest(images: list[str]) -> str:
    return hashlib.sha256("\n".join(images).encode()).hexdigest()[:16] if images else "no image"


def wait_idle(page, path: str, timeout_s: float, settle_s: float = 1.0) -> None:
    """Wait until the notebook's kernel is idle with no cell queued, and stays so for ``settle_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        left = max(1.0, deadline - time.monotonic())
        page.wait_for_function("p => window.__navlab.kernelIdle(p)", arg=path, timeout=left * 1000, polling=250)
        time.sleep(settle_s)
        if page.evaluate("p => window.__navlab.kernelIdle(p)", path):
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"{path}: the kernel did not settle within {timeout_s:.0f} s")


@dataclass
class NotebookRun:
    path: str
    open_s: float = 0.0
    run_s: float = 0.0
    errors: list[dict] = field(default_factory=list)
    not_run: list[int] = field(default_factory=list)
    run_all_result: str = ""


def run_all_cells(page, server: LabServer, path: str, timeout_s: float = 600.0) -> NotebookRun:
    """Open ``path`` (relative to the server root), wait for its kernel, run all cells, wait for idle."""
    res = NotebookRun(path)
    t0 = time.monotonic()
    page.goto(f"{server.url}lab/tree/{path}?token={server.token}", wait_until="domcontentloaded", timeout=120_000)
    page.wait_for_function("p => window.__navlab.notebook(p) !== null", arg=path, timeout=180_000, polling=250)
    # the kernel starts, or JupyterLab asks something (e.g. "Select Kernel" for a notebook without kernelspec)
    page.wait_for_function("p => window.__navlab.kernelIdle(p) || document.querySelector('.jp-Dialog') !== null",
                           arg=path, timeout=180_000, polling=250)
    dialog = page.locator(".jp-Dialog")
    if dialog.count():
        raise AssertionError(f"{path}: JupyterLab shows a dialog instead of starting the kernel: "
                             f"{dialog.first.inner_text()[:300]!r}")
    wait_idle(page, path, timeout_s=180.0)
    res.open_s = time.monotonic() - t0
    t1 = time.monotonic()
    page.evaluate("""p => {
        const app = window.jupyterapp, nb = window.__navlab.notebook(p);
        app.shell.activateById(nb.id);
        window.__navlabRunAll = undefined;
        app.commands.execute('notebook:run-all-cells').then(
            r => { window.__navlabRunAll = 'finished: ' + r; },
            e => { window.__navlabRunAll = 'failed: ' + e; });
    }""", path)
    page.wait_for_function("() => window.__navlabRunAll !== undefined", timeout=timeout_s * 1000, polling=500)
    wait_idle(page, path, timeout_s=timeout_s)
    res.run_all_result = page.evaluate("() => window.__navlabRunAll")
    res.run_s = time.monotonic() - t1
    res.errors = page.evaluate("p => window.__navlab.errors(p)", path)
    res.not_run = page.evaluate("p => window.__navlab.notRun(p)", path)
    return res


def count_panels(page, path: str, timeout_s: float = 30.0) -> int:
    """Number of top-level ``.navlab-panel`` containers, once widget views have had time to render."""
    try:
        page.wait_for_function("p => window.__navlab.panels(p).length > 0", arg=path, timeout=timeout_s * 1000,
                               polling=500)
    except Exception:  # noqa: BLE001 - no panel at all; the caller reports it
        return 0
    time.sleep(1.0)  # let the other panels' views attach too
    return int(page.evaluate("p => window.__navlab.panels(p).length", path))


@dataclass
class PanelRun:
    """What one panel did: the control moved, the button pressed, the image digest after each step."""

    index: int
    moved: str = ""
    pressed: str = ""
    before: str = ""
    after_move: str = ""
    after_press: str = ""
    seconds: float = 0.0
    final_images: int = 0


def _panel_locator(page, index: int):
    return page.locator(f".{PANEL_CLASS}:not(.{PANEL_CLASS} .{PANEL_CLASS})").nth(index)


def _move_first_slider(page, panel) -> str | None:
    """Press an arrow key on the panel's first slider handle; returns 'label: old -> new' or None."""
    sliders = panel.locator(".widget-slider")
    if sliders.count() == 0:
        return None
    slider = sliders.first
    handle = slider.locator(".noUi-handle").first
    readout = slider.locator(".widget-readout").first
    label = slider.locator("label").first.inner_text().strip() if slider.locator("label").count() else "slider"
    old = readout.inner_text().strip() if readout.count() else handle.get_attribute("aria-valuenow")
    handle.scroll_into_view_if_needed()
    for key in ("ArrowRight", "ArrowLeft"):
        handle.focus()
        page.keyboard.press(key)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            new = readout.inner_text().strip() if readout.count() else handle.get_attribute("aria-valuenow")
            if new != old:
                return f"slider {label!r}: {old} -> {new}"
            time.sleep(0.2)
    raise AssertionError(f"slider {label!r} did not move with the arrow keys (value stays {old})")


def _pick_other_option(panel) -> str | None:
    """Choose another option in the panel's first <select> (drop-down or list); None if it has none."""
    selects = panel.locator("select")
    if selects.count() == 0:
        return None
    sel = selects.first
    options = sel.locator("option")
    values = [options.nth(i).get_attribute("value") for i in range(options.count())]
    chosen = sel.evaluate("s => Array.from(s.selectedOptions).map(o => o.value)")
    others = [v for v in values if v not in chosen]
    if not others:
        raise AssertionError("the panel's first drop-down offers no other option")
    sel.scroll_into_view_if_needed()
    sel.select_option(others[0])
    texts = [options.nth(i).inner_text().strip() for i in range(options.count())]
    return f"select: {[texts[values.index(c)] for c in chosen if c in values]} -> {texts[values.index(others[0])]!r}"


def _images_digest(page, path: str, index: int) -> str:
    return _digest(page.evaluate("([p, i]) => window.__navlab.images(p, i)", [path, index]))


def _after_action(page, path: str, busy_before: int, what: str, timeout_s: float) -> None:
    """Wait for the kernel to take up the message an action sent (its busy count rises) and go idle."""
    try:
        page.wait_for_function("([p, n]) => window.__navlab.busyCount(p) > n", arg=[path, busy_before],
                               timeout=60_000, polling=100)
    except Exception as err:  # noqa: BLE001 - Playwright's TimeoutError; say what it means
        raise AssertionError(f"{path}: {what} never reached the kernel (no busy status within 60 s)") from err
    wait_idle(page, path, timeout_s, settle_s=0.5)


def exercise_panel(page, path: str, index: int, timeout_s: float = 300.0, change_wait_s: float = 10.0) -> PanelRun:
    """Move panel ``index``'s first slider (else pick another option in its first drop-down), then press
    its first button if any. After each step: wait until the kernel has taken up the widget message and
    is idle again, then record the panel's image digest; after the last step wait up to
    ``change_wait_s`` more for a new image to render."""
    run = PanelRun(index)
    t0 = time.monotonic()
    panel = _panel_locator(page, index)
    panel.scroll_into_view_if_needed()
    page.evaluate("p => window.__navlab.watch(p)", path)
    buttons = panel.locator("button.widget-button")
    has_button = buttons.count() > 0
    run.before = _images_digest(page, path, index)
    busy = page.evaluate("p => window.__navlab.busyCount(p)", path)
    moved = _move_first_slider(page, panel) or _pick_other_option(panel)
    if moved is None and not has_button:
        raise AssertionError(f"panel {index} has no slider, drop-down or button to drive (see CONTRIBUTING.md)")
    if moved is not None:
        run.moved = moved
        _after_action(page, path, busy, moved, timeout_s)
    else:
        run.moved = "(no slider or drop-down)"
    run.after_move = _images_digest(page, path, index)
    last = run.after_move if has_button else run.before  # the last step must change the figure
    if has_button:
        button = buttons.first
        run.pressed = button.inner_text().strip() or button.get_attribute("title") or "button"
        busy = page.evaluate("p => window.__navlab.busyCount(p)", path)
        button.scroll_into_view_if_needed()
        button.click()
        _after_action(page, path, busy, f"pressing {run.pressed!r}", timeout_s)
    # the view re-renders after the kernel's last message: give the new image a moment
    deadline = time.monotonic() + change_wait_s
    while True:
        now = _images_digest(page, path, index)
        if now != last or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    if has_button:
        run.after_press = now
    else:
        run.after_move = now
    run.final_images = len(page.evaluate("([p, i]) => window.__navlab.images(p, i)", [path, index]))
    run.seconds = time.monotonic() - t0
    return run


def panel_problem(run: PanelRun, what: str = "panel") -> str | None:
    """Why a driven panel fails the convention, or ``None``: it must show a figure at the end, and its
    figure must change through the last step (the button press if it has a button, else the move)."""
    if run.final_images < 1:
        return f"{what} {run.index} shows no figure after {run.moved} / {run.pressed or 'no button'}"
    if run.pressed and run.after_press == run.after_move:
        return f"{what} {run.index}: the figure did not change when '{run.pressed}' was pressed"
    if not run.pressed and run.after_move == run.before:
        return f"{what} {run.index}: the figure did not change ({run.moved})"
    return None


def wait_restored(page, timeout_s: float = 180.0) -> None:
    """Wait until JupyterLab has started and restored its layout (notifications come after this)."""
    page.wait_for_function("() => window.jupyterapp && window.jupyterapp.shell", timeout=timeout_s * 1000, polling=250)
    page.evaluate("() => window.jupyterapp.restored.then(() => true)")


def toasts(page) -> list[str]:
    """Texts of the notification toasts on screen (the news pop-up is one)."""
    return [t.strip() for t in page.locator(".Toastify__toast").all_inner_texts()]


def screenshot(page, name: str, notebook: str | None = None, cell: int | None = None) -> Path | None:
    """Save a screenshot of the page under ``results/browser/`` (scrolled to ``cell`` of ``notebook``
    when given); returns its path, or None when the page could not be photographed."""
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.png"
    try:
        if notebook is not None and cell is not None:
            page.evaluate("([p, i]) => window.__navlab.notebook(p).content.widgets[i].node.scrollIntoView()",
                          [notebook, cell])
        page.screenshot(path=str(path), timeout=30_000)
        return path
    except Exception:  # noqa: BLE001 - a dead page cannot be photographed; the failure is reported anyway
        return None
