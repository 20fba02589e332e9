"""A classroom, for real: the course hub of ``deploy/jupyterhub/`` with two students in Debian's chromium.

The hub test starts JupyterHub (its ``jupyterhub_config.py`` in test mode: shared test password, simple
spawner, smoke budget) with configurable-http-proxy from the npm install, on a free loopback port. The
student release (``navlab course release``, without the assignments) is committed into a local bare git
repository, and the nbgitpuller link of ``deploy/jupyterhub/nbgitpuller_link.py`` points at it (a
``file://`` URL: no network). Then, for alice and bob in turn, Playwright logs in through the hub's form
with the link as ``next``, waits while the hub starts their server, nbgitpuller clones and JupyterLab opens
notebook 01, and runs its first cells: the budget cell must say ``smoke`` (the hub handed the budget to the
kernel) and the grid-world cell must draw its figure. Each student must then have their own clone of
the release at its commit, in their own home; alice adds a cell and saves, and neither bob's file, nor
bob's server's view of it, nor the course repository may show it; alice's browser may not reach bob's
server. The two notebooks are photographed side by side into ``results/screenshots/hub_two_students.png``.

The other tests check the configuration's switches and the link format without starting anything.
"""

from __future__ import annotations

import json
import os
import pwd
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import pytest

from hub_driver import (HUB_CONFIG, REPO, SCREENSHOT_DIR, add_cell_and_save, cell_has_image, cell_output_text,
                        fetch_status, kernel_output, nbgitpuller_link, new_page, notebook_sources, open_link_as,
                        run_first_cells, scroll_to_cell, served_notebook_sources, side_by_side)

NOTEBOOK = "notebooks/01_q_learning_vs_sarsa.ipynb"
FOLDER = "navlab-course"  # the bare repository's name, so nbgitpuller's default folder
STUDENTS = ("alice", "bob")
SHOT = SCREENSHOT_DIR / "hub_two_students.png"


def _first_cells(nb_path: Path) -> tuple[int, int]:
    """(index of the cell that prints the budget, index of the first code cell after it): the test runs
    every cell up to and including the latter (imports, the budget, the first figure)."""
    sources = notebook_sources(nb_path)
    budget = next(i for i, s in enumerate(sources) if "Running at budget" in s)
    figure = next(i for i, s in enumerate(sources) if i > budget and "plot_grid(" in s)
    return budget, figure


@pytest.mark.slow
def test_two_students_pull_the_course_and_work_on_their_own_copies(hub, course_repo, chromium):
    t0 = time.monotonic()
    for stale in SCREENSHOT_DIR.glob("hub_failure_*.png"):  # a previous run's; this run writes its own
        stale.unlink()
    link = nbgitpuller_link(hub.url, course_repo.url, branch="main", notebook=NOTEBOOK)
    assert link.startswith(f"{hub.url}hub/user-redirect/git-pull?repo=") and f"urlpath=lab/tree/{FOLDER}/{NOTEBOOK}" in link
    path = f"{FOLDER}/{NOTEBOOK}"
    budget_cell, figure_cell = _first_cells(course_repo.release / NOTEBOOK)
    pages, log = {}, [f"hub up in {hub.started_s:.1f} s; release committed in {course_repo.seconds:.1f} s"]
    no_figure: list[str] = []
    try:
        for user in STUDENTS:
            page = pages[user] = new_page(chromium, viewport=(1100, 900))
            opened = open_link_as(page, hub, user, link, path)
            t1 = time.monotonic()
            outcome = run_first_cells(page, path, figure_cell + 1)
            log.append(f"{user}: link -> notebook open in {opened:.1f} s, cells 0-{figure_cell} ran in "
                       f"{time.monotonic() - t1:.1f} s ({outcome})")
            errors = page.evaluate("p => window.__navlab.errors(p)", path)
            assert not errors, f"{user}: cells show errors:\n" + "\n---\n".join(f"cell {e['cell']}: {e['text']}" for e in errors)
            printed = cell_output_text(page, path, budget_cell)
            assert "Running at budget 'smoke'" in printed, f"{user}: the budget cell printed {printed!r}"
            # the kernel runs in the student's own home, with their own folder for the agents they train
            seen = json.loads(kernel_output(page, path, "import json, os; print(json.dumps([os.getcwd(), "
                                            "os.environ.get('HOME'), os.environ.get('NAVLAB_USER_PRETRAINED')]))"))
            home = str(hub.homes / user)
            assert seen == [f"{home}/{FOLDER}/notebooks", home, f"{home}/navlab-results/pretrained"], (user, seen)
            if not cell_has_image(page, path, figure_cell):  # asserted at the end, once every other check ran
                no_figure.append(user)

        # each student has their own clone of the release, at its commit, in their own home
        files = {}
        for user in STUDENTS:
            clone = hub.homes / user / FOLDER
            assert (clone / ".git").is_dir(), f"{user}: no git clone at {clone}"
            head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=clone, capture_output=True, text=True).stdout.strip()
            origin = subprocess.run(["git", "remote", "get-url", "origin"], cwd=clone, capture_output=True,
                                    text=True).stdout.strip()
            assert (head, origin) == (course_repo.commit, course_repo.url), f"{user}: clone at {head} from {origin}"
            files[user] = clone / NOTEBOOK
        assert not os.path.samefile(files["alice"], files["bob"])

        # alice's edit stays hers
        marker = f"# alice's own note, saved at {time.time():.0f}: bob must never see this line"
        add_cell_and_save(pages["alice"], path, budget_cell, marker)
        assert marker in notebook_sources(files["alice"]), "alice's saved notebook lacks her new cell"
        assert marker not in notebook_sources(files["bob"]), "alice's edit reached bob's file"
        assert marker not in served_notebook_sources(pages["bob"], path), "bob's server shows alice's edit"
        released = subprocess.run(["git", "show", f"HEAD:{NOTEBOOK}"], cwd=course_repo.bare, capture_output=True,
                                  text=True).stdout
        assert released and marker not in released, "alice's edit reached the course repository"
        # and bob's server is not alice's to open (the hub answers 403/404, never bob's files)
        status = fetch_status(pages["alice"], f"/user/bob/api/contents/{FOLDER}")
        assert status in (403, 404), f"alice's browser got {status} from bob's server"

        shots = []
        for user in STUDENTS:
            scroll_to_cell(pages[user], path, budget_cell)
            shots.append((f"{user}: {urlsplit(pages[user].url).path}", pages[user].screenshot()))
        print(f"[hub] screenshot of the two students side by side: {side_by_side(shots, SHOT)}")
        assert not no_figure, (
            f"{no_figure}: cell {figure_cell} of {NOTEBOOK} (plot_grid) shows no figure in JupyterLab: something the "
            "notebook imports after `%matplotlib inline` switches matplotlib to another backend (a module-level "
            "matplotlib.use('Agg') does; use matplotlib.figure.Figure, or set Agg only outside a kernel)")
    except BaseException:
        for user, page in pages.items():
            try:
                shot = SCREENSHOT_DIR / f"hub_failure_{user}.png"
                SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(shot), timeout=30_000)
                print(f"[hub] {user} at {page.url}; screenshot: {shot}")
            except Exception:  # noqa: BLE001 - a dead page cannot be photographed
                pass
        print("[hub] " + "\n[hub] ".join(log))
        print(f"[hub] hub log tail:\n{hub.log_tail(60)}")
        raise
    finally:
        for page in pages.values():
            page.context.close()
    print("[hub] " + "; ".join(log) + f"; the test took {time.monotonic() - t0:.1f} s after the hub was up")


# --- the configuration's switches and the link, without a hub ----------------------------------------


def _load_config(env: dict[str, str], tmp_path: Path) -> dict:
    """Load jupyterhub_config.py in a fresh interpreter with only ``env``'s NAVLAB_* settings; returns the
    settings the tests look at, or ``{"error": message}`` when the file refuses them."""
    code = r"""
import json, os, pwd, sys
from types import SimpleNamespace
from traitlets.config.loader import PyFileConfigLoader
try:
    c = PyFileConfigLoader(sys.argv[1]).load_config()
except ValueError as err:
    print(json.dumps({"error": str(err)})); raise SystemExit(0)
# per-student values are callables of the spawner: a simple spawner's student, a unix user's
simple = SimpleNamespace(home_dir="/homes/alice", user=SimpleNamespace(name="alice"))
unix = SimpleNamespace(user=SimpleNamespace(name=pwd.getpwuid(os.getuid()).pw_name))
env = {k: (v(simple) if callable(v) else v) for k, v in c.Spawner.environment.items()}
env_unix = {k: v(unix) for k, v in c.Spawner.environment.items() if callable(v)}
print(json.dumps({"environment": env, "environment_unix": env_unix,
    "bind_url": c.JupyterHub.bind_url, "auth": c.JupyterHub.authenticator_class, "spawner": c.JupyterHub.spawner_class,
    "hub_port": c.JupyterHub.get("hub_port"), "api_url": c.ConfigurableHTTPProxy.get("api_url"),
    "default_url": c.Spawner.default_url, "cmd": list(c.Spawner.cmd),
    "args": list(c.Spawner.args), "homes": c.SimpleLocalProcessSpawner.get("home_dir_template"),
    "implicit_spawn": c.JupyterHub.implicit_spawn_seconds, "db_url": c.JupyterHub.db_url,
    "cookie": c.JupyterHub.cookie_secret_file, "allowed": sorted(c.Authenticator.get("allowed_users", [])),
}))
"""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("NAVLAB_")}
    proc = subprocess.run([sys.executable, "-c", code, str(HUB_CONFIG)], env={**clean, **env}, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_course_mode_is_the_default_and_uses_unix_users(tmp_path):
    pytest.importorskip("traitlets")
    cfg = _load_config({}, tmp_path)
    assert cfg["auth"] == "pam" and cfg["spawner"] == "localprocess"
    assert cfg["bind_url"] == "http://:8000"
    assert cfg["environment"]["NAVLAB_BUDGET"] == "quick"
    assert cfg["environment"]["JUPYTER_CONFIG_PATH"] == str(REPO / "jupyter-config")
    # a unix student's trained agents and checkpoints go to their own home, never into the shared kit
    home = Path(pwd.getpwuid(os.getuid()).pw_dir)
    assert cfg["environment_unix"] == {
        "NAVLAB_USER_PRETRAINED": str(home / "navlab-results" / "pretrained"),
        **{f"NAVLAB_CH0{n}_RUNS": str(home / "navlab-results" / f"ch0{n}" / "train") for n in (2, 5, 6)}}
    assert cfg["default_url"] == "/lab" and cfg["implicit_spawn"] > 0
    assert cfg["cmd"] == [str(Path(sys.prefix).resolve() / "bin" / "jupyterhub-singleuser")]
    assert cfg["args"] == [] and cfg["homes"] is None
    # the database and cookie secret go where the hub is started, unless NAVLAB_HUB_STATE says otherwise
    assert cfg["db_url"] == f"sqlite:///{tmp_path.resolve() / 'jupyterhub.sqlite'}"


def test_test_mode_switches(tmp_path):
    env = {"NAVLAB_HUB_MODE": "test", "NAVLAB_HUB_PORT": "18123", "NAVLAB_HUB_STATE": str(tmp_path / "state"),
           "NAVLAB_HUB_HOMES": str(tmp_path / "homes"), "NAVLAB_HUB_PASSWORD": "a-test-password",
           "NAVLAB_HUB_USERS": "bob,alice", "NAVLAB_BUDGET": "smoke"}
    cfg = _load_config(env, tmp_path)
    assert cfg["bind_url"] == "http://127.0.0.1:18123"
    assert cfg["auth"] == "shared-password" and cfg["spawner"] == "simple"
    assert cfg["homes"] == str((tmp_path / "homes").resolve() / "{username}")
    assert cfg["environment"]["NAVLAB_BUDGET"] == "smoke" and cfg["allowed"] == ["alice", "bob"]
    assert cfg["environment"]["NAVLAB_USER_PRETRAINED"] == "/homes/alice/navlab-results/pretrained"
    assert "--LabApp.expose_app_in_browser=True" in cfg["args"]
    assert cfg["hub_port"] not in (None, 8081) and cfg["api_url"].startswith("http://127.0.0.1:")
    assert cfg["cookie"] == str((tmp_path / "state").resolve() / "jupyterhub_cookie_secret")


@pytest.mark.parametrize("env, refusal", [
    ({"NAVLAB_HUB_MODE": "test", "NAVLAB_HUB_IP": "0.0.0.0"}, "127.0.0.1 only"),
    ({"NAVLAB_HUB_AUTH": "shared-password", "NAVLAB_HUB_PASSWORD": "a-test-password"}, "NAVLAB_HUB_MODE=test"),
    ({"NAVLAB_HUB_SPAWNER": "simple", "NAVLAB_HUB_HOMES": "/tmp/x"}, "NAVLAB_HUB_MODE=test"),
    ({"NAVLAB_HUB_MODE": "classroom"}, "use 'course' or 'test'"),
], ids=["test-mode-off-loopback", "shared-password-in-a-course", "simple-spawner-in-a-course", "unknown-mode"])
def test_insecure_switches_are_refused_outside_test_mode(env, refusal, tmp_path):
    env = {"NAVLAB_HUB_STATE": str(tmp_path / "state"), "NAVLAB_HUB_HOMES": str(tmp_path / "h"),
           "NAVLAB_HUB_PASSWORD": "a-test-password", **env}
    cfg = _load_config(env, tmp_path)
    assert refusal in cfg.get("error", ""), cfg


def test_nbgitpuller_link_format():
    link = nbgitpuller_link("https://hub.example.edu/", "https://github.com/ORG/navlab-course")
    assert link == ("https://hub.example.edu/hub/user-redirect/git-pull?repo=https%3A%2F%2Fgithub.com%2FORG%2F"
                    "navlab-course&branch=main&urlpath=lab/tree/navlab-course/notebooks/01_q_learning_vs_sarsa.ipynb")
    # another folder in the students' homes: nbgitpuller's targetpath, and the path follows it
    q = parse_qs(urlsplit(nbgitpuller_link("http://h", "file:///srv/a b/course.git", folder="rl", branch="s24")).query)
    assert q == {"repo": ["file:///srv/a b/course.git"], "branch": ["s24"], "targetpath": ["rl"],
                 "urlpath": ["lab/tree/rl/notebooks/01_q_learning_vs_sarsa.ipynb"]}
