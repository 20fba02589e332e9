"""Run the course hub of ``deploy/jupyterhub/`` for real and drive it in Debian's chromium (``tests/deploy/``).

- :func:`hub_missing_reason`: what is missing to run it (jupyterhub, nbgitpuller, configurable-http-proxy,
  node, git, chromium/playwright), with the command that installs it.
- :func:`make_course_repo`: the student release (``navlab.course.release.release``, no assignments) committed
  into a local bare git repository, the ``file://`` URL the hub's nbgitpuller clones from (no network).
- :func:`start_hub` / :class:`Hub`: ``jupyterhub -f deploy/jupyterhub/jupyterhub_config.py`` in test mode on a
  free loopback port, its database, cookie secret and students' homes in a temporary folder, in a process
  group of its own; :meth:`Hub.stop` stops it and then kills whatever it left (its descendants, and any
  process working inside the temporary folder), and returns what it had to kill.
- page helpers: log in through the hub's form, follow the link until JupyterLab shows the notebook, run the
  first cells, read a cell's output, add a cell and save, and compose two screenshots side by side.

The JupyterLab-side helpers (``window.__navlab``, :func:`new_page`, :func:`wait_idle`) are the browser tests'
own, imported from ``tests/browser/navlab_lab_driver.py``.
"""

from __future__ import annotations

import importlib.util
import json
import os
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
from urllib.parse import quote

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "browser"))
from navlab_lab_driver import (CHROMIUM, browser_missing_reason, in_ci, new_page,  # noqa: E402,F401
                               wait_idle)

HUB_DIR = REPO / "deploy" / "jupyterhub"
HUB_CONFIG = HUB_DIR / "jupyterhub_config.py"
#: where the side-by-side screenshot goes (``results/`` is git-ignored)
SCREENSHOT_DIR = REPO / "results" / "screenshots"
HUB_INSTALL_HINT = ("`make setup-test` installs them: the pip extra `hub` (jupyterhub, nbgitpuller; by hand: "
                    "`.venv/bin/pip install -c constraints.txt -e '.[hub]'`) and JupyterHub's proxy with npm "
                    "(`npm ci --prefix .venv/node` on deploy/jupyterhub/proxy/package*.json; needs Node.js >= 20 "
                    "and npm, e.g. from NodeSource: Debian 12's own nodejs 18 is too old)")


def _load_link_module():
    spec = importlib.util.spec_from_file_location("navlab_nbgitpuller_link", HUB_DIR / "nbgitpuller_link.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


#: the instructor's link generator, the very function the README tells them to use
nbgitpuller_link = _load_link_module().nbgitpuller_link


def proxy_path() -> Path | None:
    """configurable-http-proxy: ``$NAVLAB_HUB_PROXY``, the pinned copy in ``<venv>/node`` (``make setup-test``),
    the kit's ``.venv/node``, or the one on PATH; ``None`` when there is none."""
    if os.environ.get("NAVLAB_HUB_PROXY"):
        return Path(os.environ["NAVLAB_HUB_PROXY"])
    for base in (Path(sys.prefix) / "node", REPO / ".venv" / "node"):
        p = base / "node_modules" / ".bin" / "configurable-http-proxy"
        if p.is_file():
            return p
    found = shutil.which("configurable-http-proxy")
    return Path(found) if found else None


def hub_missing_reason() -> str | None:
    """Why the hub test cannot run here (and how to fix it), or ``None`` when every piece is present."""
    missing = []
    for module in ("jupyterhub", "nbgitpuller"):
        if importlib.util.find_spec(module) is None:
            missing.append(f"the pip package {module}")
    if not (Path(sys.prefix) / "bin" / "jupyterhub-singleuser").is_file() and "the pip package jupyterhub" not in missing:
        missing.append(f"jupyterhub-singleuser in {sys.prefix}/bin")
    if proxy_path() is None:
        missing.append("configurable-http-proxy")
    if shutil.which("node") is None:
        missing.append("node (configurable-http-proxy is a Node.js program)")
    if shutil.which("git") is None:
        missing.append("git (nbgitpuller clones with it)")
    reasons = []
    if missing:
        reasons.append("missing " + ", ".join(missing) + "; " + HUB_INSTALL_HINT)
    browser = browser_missing_reason()
    if browser:
        reasons.append(browser)
    return "; and ".join(reasons) or None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _git(*args: str, cwd: Path) -> str:
    env = dict(os.environ, GIT_TERMINAL_PROMPT="0")
    proc = subprocess.run(["git", "-c", "user.name=navlab-test", "-c", "user.email=navlab-test@localhost",
                           "-c", "init.defaultBranch=main", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"git {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return proc.stdout.strip()


@dataclass
class CourseRepo:
    """The student release in a local git repository. ``url`` is what the nbgitpuller link names."""

    release: Path
    bare: Path
    url: str
    commit: str
    seconds: float


def make_course_repo(root: Path, name: str = "navlab-course") -> CourseRepo:
    """``navlab.course.release.release(names=[])`` into ``root/release``, committed on branch ``main`` and
    pushed into the bare repository ``root/<name>`` (its ``file://`` URL: git honours ``--depth`` there)."""
    from navlab.course.release import release

    t0 = time.monotonic()
    tree = root / "release"
    release(tree, names=[])
    _git("init", "-q", "-b", "main", cwd=tree)
    _git("add", "-A", cwd=tree)
    _git("commit", "-q", "-m", "navlab student release", cwd=tree)
    bare = root / name
    _git("init", "-q", "--bare", "-b", "main", str(bare), cwd=root)
    _git("push", "-q", str(bare), "main", cwd=tree)
    return CourseRepo(tree, bare, bare.as_uri(), _git("rev-parse", "HEAD", cwd=tree), time.monotonic() - t0)


def _alive(proc) -> bool:
    """A psutil process that still runs (a zombie waiting for its parent does not)."""
    import psutil

    try:
        return proc.is_running() and proc.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@dataclass
class Hub:
    """A running hub. ``url`` ends in ``/``; students' homes are ``homes/<name>``."""

    proc: subprocess.Popen
    url: str
    root: Path
    homes: Path
    password: str
    log_path: Path
    started_s: float = 0.0
    killed: list[str] = field(default_factory=list)

    def log_tail(self, n: int = 80) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return "(no hub log)"

    def _leftovers(self) -> list:
        """Processes of this hub still alive: its descendants, and any process working inside its folder
        (a student's server or kernel whose parent died)."""
        import psutil

        found = {}
        try:
            for p in psutil.Process(self.proc.pid).children(recursive=True):
                found[p.pid] = p
        except psutil.NoSuchProcess:
            pass
        root = str(self.root)
        for p in psutil.process_iter(["pid", "cwd"]):
            cwd = p.info.get("cwd") or ""
            if (cwd == root or cwd.startswith(root + os.sep)) and p.pid != os.getpid():
                found[p.pid] = p
        return [p for p in found.values() if _alive(p)]

    def stop(self, timeout: float = 60.0) -> list[str]:
        """SIGTERM the hub (it stops the students' servers and the proxy itself), then SIGTERM/SIGKILL the
        process group of anything left. Returns ``'pid cmdline'`` of what had to be killed."""
        import psutil

        before = self._leftovers()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                pass
        own_group = os.getpgid(0)
        survivors = list({p.pid: p for p in before + self._leftovers() if _alive(p)}.values())
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for p in survivors:
                try:
                    pgid = os.getpgid(p.pid)
                    if pgid != own_group:
                        os.killpg(pgid, sig)
                    else:
                        p.send_signal(sig)
                except (ProcessLookupError, psutil.NoSuchProcess, PermissionError):
                    pass
            gone, survivors = psutil.wait_procs(survivors, timeout=10)
            self.killed += [f"{p.pid}" for p in gone]
            if not survivors:
                break
        if self.proc.poll() is None:  # the hub itself, should SIGTERM not have been enough
            self.proc.kill()
            self.proc.wait(timeout=10)
        return self.killed


def start_hub(root: Path, *, budget: str = "smoke", users: tuple[str, ...] = ("alice", "bob"),
              timeout: float = 240.0) -> Hub:
    """Start the course hub in test mode; wait until ``/hub/health`` answers through the proxy.

    ``root`` holds ``state/`` (database, cookie secret, pid files), ``homes/`` and ``jupyterhub.log``.
    Raises ``RuntimeError`` with the log's tail when the hub does not come up (and leaves nothing running).
    """
    state, homes = root / "state", root / "homes"
    homes.mkdir(parents=True, exist_ok=True)
    port, password = _free_port(), "navlab-class-" + os.urandom(6).hex()
    chp = proxy_path()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NAVLAB_HUB_", "JUPYTER", "JPY_"))}
    env.pop("MPLBACKEND", None)  # the students' kernels use the notebook's inline backend
    env.update({
        "NAVLAB_HUB_MODE": "test", "NAVLAB_HUB_PORT": str(port), "NAVLAB_HUB_STATE": str(state),
        "NAVLAB_HUB_HOMES": str(homes), "NAVLAB_HUB_PASSWORD": password, "NAVLAB_HUB_USERS": ",".join(users),
        "NAVLAB_HUB_VENV": sys.prefix, "NAVLAB_BUDGET": budget, "PYTHONUNBUFFERED": "1",
        # configurable-http-proxy from the npm install, found on PATH as an instructor's hub would find it
        "PATH": f"{chp.parent}{os.pathsep}{env.get('PATH', '')}" if chp else env.get("PATH", ""),
    })
    if chp:
        env["NAVLAB_HUB_PROXY"] = str(chp)
    log_path = root / "jupyterhub.log"
    t0 = time.monotonic()
    with open(log_path, "wb") as log:
        # a session of its own: the hub's signals and process group are not pytest's
        proc = subprocess.Popen([sys.executable, "-m", "jupyterhub", "-f", str(HUB_CONFIG)], cwd=root, env=env,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
    hub = Hub(proc, f"http://127.0.0.1:{port}/", root, homes, password, log_path)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            hub.stop()
            raise RuntimeError(f"JupyterHub exited with {proc.returncode}:\n{hub.log_tail()}")
        try:
            with urllib.request.urlopen(hub.url + "hub/health", timeout=5) as resp:  # noqa: S310 - loopback
                if resp.status == 200:
                    hub.started_s = time.monotonic() - t0
                    return hub
        except (urllib.error.URLError, OSError):
            pass
        time.sleep(0.5)
    hub.stop()
    raise RuntimeError(f"JupyterHub did not answer within {timeout:.0f} s:\n{hub.log_tail()}")


# --- the page side -------------------------------------------------------------------------------


def open_link_as(page, hub: Hub, user: str, link: str, notebook: str, timeout_s: float = 420.0) -> float:
    """Log in as ``user`` through the hub's login form with ``next=<link>``, then wait while the hub starts
    the server, nbgitpuller clones and JupyterLab opens ``notebook`` (a path under the student's home).
    Returns the seconds from the login page to the open notebook."""
    t0 = time.monotonic()
    path = link.split("://", 1)[-1].split("/", 1)[1]  # "hub/user-redirect/git-pull?..."
    page.goto(f"{hub.url}hub/login?next={quote('/' + path, safe='')}", wait_until="domcontentloaded",
              timeout=120_000)
    page.fill("#username_input", user)
    page.fill("#password_input", hub.password)
    page.click("#login_submit")
    page.wait_for_function("p => window.__navlab && window.__navlab.notebook(p) !== null", arg=notebook,
                           timeout=timeout_s * 1000, polling=500)
    if f"/user/{user}/lab" not in page.url:
        raise AssertionError(f"{user}: JupyterLab opened at {page.url}, not under /user/{user}/lab")
    return time.monotonic() - t0


def run_first_cells(page, notebook: str, n: int, timeout_s: float = 420.0) -> str:
    """Wait for the kernel, then run cells ``0 .. n-1`` (JupyterLab's "Run All Above Selected Cell" with
    cell ``n`` selected) and wait until the kernel is idle again. Returns the command's outcome."""
    page.wait_for_function("p => window.__navlab.kernelIdle(p) || document.querySelector('.jp-Dialog') !== null",
                           arg=notebook, timeout=300_000, polling=250)
    dialog = page.locator(".jp-Dialog")
    if dialog.count():
        raise AssertionError(f"{notebook}: JupyterLab shows a dialog instead of starting the kernel: "
                             f"{dialog.first.inner_text()[:300]!r}")
    wait_idle(page, notebook, timeout_s=180.0)
    page.evaluate("""([p, n]) => {
        const app = window.jupyterapp, nb = window.__navlab.notebook(p);
        app.shell.activateById(nb.id);
        nb.content.activeCellIndex = n;
        window.__navlabRunAbove = undefined;
        app.commands.execute('notebook:run-all-above').then(
            r => { window.__navlabRunAbove = 'finished: ' + r; },
            e => { window.__navlabRunAbove = 'failed: ' + e; });
    }""", [notebook, n])
    page.wait_for_function("() => window.__navlabRunAbove !== undefined", timeout=timeout_s * 1000, polling=500)
    wait_idle(page, notebook, timeout_s=timeout_s)
    return page.evaluate("() => window.__navlabRunAbove")


def cell_output_text(page, notebook: str, index: int) -> str:
    """The text of cell ``index``'s outputs (stream text and text/plain), from the notebook model."""
    return page.evaluate("""([p, i]) => {
        const c = window.__navlab.notebook(p).content.widgets[i];
        return c.model.outputs.toJSON().map(o => [].concat(o.text || (o.data && o.data['text/plain']) || []).join('')).join('\\n');
    }""", [notebook, index])


def kernel_output(page, notebook: str, code: str, timeout_s: float = 120.0) -> str:
    """Run ``code`` in the notebook's kernel without touching the notebook (no cell, no history) and
    return what it printed (stream text)."""
    return page.evaluate("""async ([p, code, ms]) => {
        const k = window.__navlab.notebook(p).sessionContext.session.kernel;
        let out = '';
        const future = k.requestExecute({code, silent: false, store_history: false});
        future.onIOPub = m => { if (m.header.msg_type === 'stream') out += m.content.text; };
        const timeout = new Promise((_, reject) => setTimeout(() => reject(new Error('kernel timeout')), ms));
        await Promise.race([future.done, timeout]);
        return out;
    }""", [notebook, code, timeout_s * 1000])


def cell_has_image(page, notebook: str, index: int) -> bool:
    return page.evaluate("""([p, i]) => window.__navlab.notebook(p).content.widgets[i].model.outputs.toJSON()
        .some(o => o.data && o.data['image/png'])""", [notebook, index])


def add_cell_and_save(page, notebook: str, after: int, source: str) -> None:
    """Insert a code cell holding ``source`` below cell ``after`` and save the notebook (what a student's
    Ctrl-S does); waits until the save went through."""
    page.evaluate("""async ([p, i, src]) => {
        const app = window.jupyterapp, nb = window.__navlab.notebook(p);
        app.shell.activateById(nb.id);
        nb.content.activeCellIndex = i;
        await app.commands.execute('notebook:insert-cell-below');
        nb.content.activeCell.model.sharedModel.setSource(src);
        await nb.context.save();
    }""", [notebook, after, source])


def served_notebook_sources(page, notebook: str) -> list[str]:
    """The cell sources of ``notebook`` as the page's own server holds it (its contents API)."""
    return page.evaluate("""async p => {
        const m = await window.jupyterapp.serviceManager.contents.get(p, {content: true, type: 'notebook'});
        return m.content.cells.map(c => [].concat(c.source).join(''));
    }""", notebook)


def fetch_status(page, url_path: str) -> int:
    """The HTTP status the page's browser gets for ``url_path`` (its cookies, redirects followed)."""
    return page.evaluate("async u => (await fetch(u, {credentials: 'same-origin'})).status", url_path)


def scroll_to_cell(page, notebook: str, index: int) -> None:
    page.evaluate("([p, i]) => window.__navlab.notebook(p).content.widgets[i].node.scrollIntoView()", [notebook, index])
    time.sleep(0.5)


def side_by_side(images: list[tuple[str, bytes]], out: Path) -> Path:
    """Compose PNG screenshots left to right, each under its label, into ``out`` (written atomically)."""
    import io

    from PIL import Image, ImageDraw, ImageFont

    shots = [(label, Image.open(io.BytesIO(png)).convert("RGB")) for label, png in images]
    try:
        font = ImageFont.load_default(size=22)
    except TypeError:  # Pillow < 10.1: the small bitmap font
        font = ImageFont.load_default()
    band, gap = 40, 12
    width = sum(im.width for _, im in shots) + gap * (len(shots) - 1)
    height = band + max(im.height for _, im in shots)
    canvas = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(canvas)
    x = 0
    for label, im in shots:
        draw.text((x + 10, 8), label, fill="black", font=font)
        canvas.paste(im, (x, band))
        x += im.width + gap
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    canvas.save(tmp, format="PNG")
    tmp.replace(out)
    return out


def notebook_sources(path: Path) -> list[str]:
    """The cell sources of a notebook file on disk."""
    return ["".join(c.get("source", "")) for c in json.loads(path.read_text())["cells"]]
