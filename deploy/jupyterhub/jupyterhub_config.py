"""JupyterHub configuration for a navlab course hub: one JupyterLab per student, the class material
put into each student's home by an nbgitpuller link (see README.md in this folder).

Run it with ``jupyterhub -f deploy/jupyterhub/jupyterhub_config.py`` from the Python environment the
kit is installed in (``pip install -c constraints.txt -e '.[hub]'``). Every switch is an environment
variable, read once when the hub starts:

Mode
  ``NAVLAB_HUB_MODE``        ``course`` (default) or ``test``. ``test`` is what ``tests/deploy/`` runs: the
                             shared-password authenticator, the simple spawner (no unix users, homes under
                             ``NAVLAB_HUB_HOMES``), loopback only, free internal ports, long timeouts,
                             and JupyterLab's app object exposed to the page (the test drives it).
                             ``test`` refuses to listen on anything but 127.0.0.1.

Who logs in (``NAVLAB_HUB_AUTH``)
  ``pam``                    (course default) the machine's own unix accounts and passwords; each student is
                             a unix user, and their server runs as that user (LocalProcessSpawner), so unix
                             permissions keep one student out of another's home.
  ``native``                 JupyterHub's NativeAuthenticator (``pip install jupyterhub-nativeauthenticator``):
                             students sign up on the hub's page, an admin (``NAVLAB_HUB_ADMINS``) approves them
                             at ``/hub/authorize``. It keeps passwords, not unix accounts: create one unix
                             account per approved student (``adduser --disabled-password NAME``) for the
                             LocalProcessSpawner to run their server as.
  ``shared-password``        (test default; ``test`` mode only) every allowed user logs in with one password,
                             ``NAVLAB_HUB_PASSWORD`` (8+ characters). JupyterHub's ``SharedPasswordAuthenticator``,
                             which replaced ``DummyAuthenticator.password`` (deprecated in JupyterHub 5.3).
                             Anyone with the password can log in as anyone: tests only.
  ``NAVLAB_HUB_USERS``       comma-separated usernames allowed to log in (default: anyone the authenticator
                             accepts; with ``pam`` that is every unix account, so set it for a course).
  ``NAVLAB_HUB_ADMINS``      comma-separated admin usernames (the instructor).
  ``NAVLAB_HUB_CREATE_USERS`` ``1``: with ``pam``, create the unix account of a listed user who does not have
                             one yet (the hub must run as root; accounts get no password, so pair it with
                             ``native`` or set passwords yourself).

Where students' servers run (``NAVLAB_HUB_SPAWNER``)
  ``local``                  (course default) LocalProcessSpawner: one process per student, as that unix user,
                             in their home directory.
  ``simple``                 (test default; ``test`` mode only) SimpleLocalProcessSpawner: every server runs as
                             the hub's own user, home ``NAVLAB_HUB_HOMES/<username>``. No isolation at all.
  ``NAVLAB_HUB_HOMES``       the folder that holds the simple spawner's homes (test mode; required there).
  ``NAVLAB_HUB_VENV``        the Python environment the students' servers and kernels run from (default: the
                             one running the hub). It must hold the kit, JupyterLab, ``jupyterhub-singleuser``
                             and nbgitpuller, and every student must be able to read it (e.g. /opt/navlab/.venv).
  ``NAVLAB_BUDGET``          the training budget the students' kernels get (``quick`` by default; the chapter
                             notebooks read it; the test uses ``smoke``).
  (not a switch)             each student's kernels also get ``NAVLAB_USER_PRETRAINED`` and ``NAVLAB_CHNN_RUNS``
                             under ``~/navlab-results/``: the agents they train stay in their own home.

Network and state
  ``NAVLAB_HUB_IP``          the address the hub listens on (course default: every interface; test: 127.0.0.1).
  ``NAVLAB_HUB_PORT``        its port (default 8000; the test passes a free one).
  ``NAVLAB_HUB_SSL_CERT`` / ``NAVLAB_HUB_SSL_KEY``  TLS files; without them the hub speaks plain http, so put it
                             behind an HTTPS reverse proxy (students type passwords into it).
  ``NAVLAB_HUB_STATE``       the folder for the hub's database, cookie secret and pid files (default: the folder
                             jupyterhub is started in; the test uses a temporary one). Keep it private (0700).
  ``NAVLAB_HUB_PROXY``       the ``configurable-http-proxy`` program (default: the pinned copy that ``make
                             setup-test`` installs into ``<venv>/node``, else the one on PATH).
"""

from __future__ import annotations

import os
import pwd
import socket
import sys
from pathlib import Path

c = get_config()  # noqa: F821 - injected by JupyterHub's config loader

KIT = Path(__file__).resolve().parents[2]
MODE = os.environ.get("NAVLAB_HUB_MODE", "course").strip().lower()
if MODE not in {"course", "test"}:
    raise ValueError(f"NAVLAB_HUB_MODE={MODE!r}: use 'course' or 'test'")
TEST = MODE == "test"


def _env_list(name: str) -> set[str]:
    return {u.strip() for u in os.environ.get(name, "").split(",") if u.strip()}


def _free_port() -> int:
    """A loopback port that is free now (test mode: two hubs, e.g. two pytest workers, never share one)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- network --------------------------------------------------------------------------------------
IP = os.environ.get("NAVLAB_HUB_IP", "127.0.0.1" if TEST else "")
PORT = int(os.environ.get("NAVLAB_HUB_PORT", "8000"))
if TEST and IP != "127.0.0.1":
    # test mode lets anyone with the shared password in as anyone: never on a reachable address
    raise ValueError(f"NAVLAB_HUB_MODE=test listens on 127.0.0.1 only, not NAVLAB_HUB_IP={IP!r}")
cert, key = os.environ.get("NAVLAB_HUB_SSL_CERT"), os.environ.get("NAVLAB_HUB_SSL_KEY")
c.JupyterHub.bind_url = f"{'https' if cert else 'http'}://{IP}:{PORT}"
if cert:
    c.JupyterHub.ssl_cert, c.JupyterHub.ssl_key = cert, key
if TEST:
    # the hub's own API port and the proxy's API port default to 8081/8001: pick free ones instead
    c.JupyterHub.hub_ip = "127.0.0.1"
    c.JupyterHub.hub_port = _free_port()
    c.ConfigurableHTTPProxy.api_url = f"http://127.0.0.1:{_free_port()}"

# --- state: database, cookie secret, pid files -----------------------------------------------------
STATE = Path(os.environ.get("NAVLAB_HUB_STATE", os.getcwd())).resolve()
STATE.mkdir(parents=True, exist_ok=True, mode=0o700)
c.JupyterHub.db_url = f"sqlite:///{STATE / 'jupyterhub.sqlite'}"
c.JupyterHub.cookie_secret_file = str(STATE / "jupyterhub_cookie_secret")
c.JupyterHub.pid_file = str(STATE / "jupyterhub.pid")
c.ConfigurableHTTPProxy.pid_file = str(STATE / "jupyterhub-proxy.pid")
# make setup-test installs the pinned proxy into <venv>/node (deploy/jupyterhub/proxy/package-lock.json)
_proxies = [Path(sys.prefix) / "node", KIT / ".venv" / "node"]
_proxies = [p / "node_modules" / ".bin" / "configurable-http-proxy" for p in _proxies]
c.ConfigurableHTTPProxy.command = [os.environ.get("NAVLAB_HUB_PROXY")
                                   or next((str(p) for p in _proxies if p.is_file()), "configurable-http-proxy")]
# stop every student's server and the proxy when the hub stops (JupyterHub's defaults, stated because the
# test relies on them to leave no process behind)
c.JupyterHub.cleanup_servers = True
c.JupyterHub.cleanup_proxy = True

# --- who logs in --------------------------------------------------------------------------------------
AUTH = os.environ.get("NAVLAB_HUB_AUTH", "shared-password" if TEST else "pam").strip().lower()
users, admins = _env_list("NAVLAB_HUB_USERS"), _env_list("NAVLAB_HUB_ADMINS")
if AUTH == "pam":
    c.JupyterHub.authenticator_class = "pam"
    c.LocalAuthenticator.create_system_users = os.environ.get("NAVLAB_HUB_CREATE_USERS", "") == "1"
elif AUTH == "native":
    c.JupyterHub.authenticator_class = "native"  # jupyterhub-nativeauthenticator
    c.NativeAuthenticator.open_signup = False  # a sign-up waits for an admin's approval
    c.NativeAuthenticator.minimum_password_length = 10
    c.NativeAuthenticator.check_common_password = True
    # its sign-up and approval pages live in the package's own templates
    import nativeauthenticator  # noqa: E402

    c.JupyterHub.template_paths = [os.path.join(os.path.dirname(nativeauthenticator.__file__), "templates")]
elif AUTH == "shared-password":
    if not TEST:
        raise ValueError("NAVLAB_HUB_AUTH=shared-password lets anyone with the password in as anyone: "
                         "it is for NAVLAB_HUB_MODE=test (loopback) only")
    c.JupyterHub.authenticator_class = "shared-password"
    c.SharedPasswordAuthenticator.user_password = os.environ["NAVLAB_HUB_PASSWORD"]
else:
    raise ValueError(f"NAVLAB_HUB_AUTH={AUTH!r}: use pam, native or shared-password")
if users:
    c.Authenticator.allowed_users = users
elif TEST or AUTH == "native":
    c.Authenticator.allow_all = True  # native: only approved sign-ups get in anyway
if admins:
    c.Authenticator.admin_users = admins

# --- the students' servers ---------------------------------------------------------------------------
SPAWNER = os.environ.get("NAVLAB_HUB_SPAWNER", "simple" if TEST else "local").strip().lower()
VENV = Path(os.environ.get("NAVLAB_HUB_VENV", sys.prefix)).resolve()
if SPAWNER == "local":
    c.JupyterHub.spawner_class = "localprocess"
elif SPAWNER == "simple":
    if not TEST:
        raise ValueError("NAVLAB_HUB_SPAWNER=simple runs every student as one unix user with no isolation: "
                         "it is for NAVLAB_HUB_MODE=test only")
    c.JupyterHub.spawner_class = "simple"
    c.SimpleLocalProcessSpawner.home_dir_template = str(Path(os.environ["NAVLAB_HUB_HOMES"]).resolve() / "{username}")
else:
    raise ValueError(f"NAVLAB_HUB_SPAWNER={SPAWNER!r}: use local or simple")

c.Spawner.cmd = [str(VENV / "bin" / "jupyterhub-singleuser")]
c.Spawner.default_url = "/lab"


def _in_student_home(*parts: str):
    """An environment value computed per student: ``~student/navlab-results/<parts>``. The kit writes the
    agents a student trains under ``<kit>/results/`` unless told otherwise, and the kit is shared (and
    read-only to students): each student's own go to their home instead, outside the nbgitpuller clone
    (so a later pull never meets them)."""

    def value(spawner) -> str:
        home = getattr(spawner, "home_dir", "") or pwd.getpwnam(spawner.user.name).pw_dir
        return str(Path(home, "navlab-results", *parts))

    return value


c.Spawner.environment = {
    "NAVLAB_BUDGET": os.environ.get("NAVLAB_BUDGET", "quick"),
    # navlab.pretrained.user_dir and the chunked trainings' checkpoint folders (experiments/chNN_train.py)
    "NAVLAB_USER_PRETRAINED": _in_student_home("pretrained"),
    "NAVLAB_CH02_RUNS": _in_student_home("ch02", "train"),
    "NAVLAB_CH05_RUNS": _in_student_home("ch05", "train"),
    "NAVLAB_CH06_RUNS": _in_student_home("ch06", "train"),
    # the kit's Python first (its kernels, git stays where it is), then the hub's PATH
    "PATH": f"{VENV / 'bin'}{os.pathsep}{os.environ.get('PATH', '/usr/local/bin:/usr/bin:/bin')}",
    # the kit's JupyterLab settings (no news pop-up, no update check); a student's ~/.jupyter still wins
    "JUPYTER_CONFIG_PATH": str(KIT / "jupyter-config"),
    # nbgitpuller's links open JupyterLab, not the classic notebook
    "NBGITPULLER_APP": "lab",
}
# a link for a student whose server is not running starts it at once instead of showing "Launch server"
# (that is what makes one nbgitpuller link enough: log in, wait, land in the notebook)
c.JupyterHub.implicit_spawn_seconds = 0.5
# a class starting at once on a small machine: let servers take their time rather than fail
c.Spawner.start_timeout = 300 if TEST else 120
c.Spawner.http_timeout = 300 if TEST else 120
c.JupyterHub.concurrent_spawn_limit = 20
args = []
if TEST:
    # the test drives JupyterLab through window.jupyterapp (the switch JupyterLab's own galata tests use)
    args.append("--LabApp.expose_app_in_browser=True")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        args.append("--allow-root")  # CI containers run as root; the simple spawner keeps the hub's user
c.Spawner.args = args
