"""The nbgitpuller link that puts the student release into a student's home on the course hub.

    python deploy/jupyterhub/nbgitpuller_link.py --hub https://hub.example.edu \\
        --repo https://github.com/ORG/navlab-course [--branch main] [--notebook notebooks/01_q_learning_vs_sarsa.ipynb]

prints::

    https://hub.example.edu/hub/user-redirect/git-pull?repo=https%3A%2F%2Fgithub.com%2FORG%2Fnavlab-course&branch=main&urlpath=lab/tree/navlab-course/notebooks/01_q_learning_vs_sarsa.ipynb

A student who opens it logs in (if not yet), the hub starts their server, nbgitpuller clones the repository
into ``~/<folder>`` (or, on later clicks, pulls the instructor's new commits and merges them with the
student's own edits, which win), and JupyterLab opens the notebook. ``tests/deploy/`` builds its link with
this same function. nbgitpuller's web form (https://nbgitpuller.readthedocs.io/en/latest/link.html) makes
the same links.
"""

from __future__ import annotations

import argparse
from urllib.parse import quote

DEFAULT_NOTEBOOK = "notebooks/01_q_learning_vs_sarsa.ipynb"


def default_folder(repo: str) -> str:
    """The folder nbgitpuller clones ``repo`` into when the link names none: the URL's last path part
    (``.../navlab-course`` -> ``navlab-course``; a ``.git`` suffix stays, as nbgitpuller keeps it)."""
    return repo.rstrip("/").split("/")[-1]


def nbgitpuller_link(hub: str, repo: str, *, branch: str = "main", notebook: str = DEFAULT_NOTEBOOK,
                     folder: str | None = None) -> str:
    """An nbgitpuller link.

    Args:
        hub: the hub's public address, e.g. ``https://hub.example.edu`` (a trailing ``/`` is fine).
        repo: the git URL the hub's servers clone from (``https://...``; ``file:///...`` in the test).
        branch: the branch to pull.
        notebook: the file JupyterLab opens, relative to the repository's top.
        folder: the folder in the student's home (default: :func:`default_folder`); a different one adds
            nbgitpuller's ``targetpath``.
    Returns:
        ``<hub>/hub/user-redirect/git-pull?repo=...&branch=...&urlpath=lab/tree/<folder>/<notebook>``.
    """
    target = folder or default_folder(repo)
    params = {"repo": repo, "branch": branch}
    if target != default_folder(repo):
        params["targetpath"] = target
    params["urlpath"] = f"lab/tree/{target}/{notebook.lstrip('/')}"
    # every value escaped, the repository URL fully; urlpath keeps its slashes (readable, decoded the same)
    query = "&".join(f"{k}={quote(v, safe='/' if k == 'urlpath' else '')}" for k, v in params.items())
    return f"{hub.rstrip('/')}/hub/user-redirect/git-pull?{query}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hub", required=True, help="the hub's public address, e.g. https://hub.example.edu")
    parser.add_argument("--repo", required=True, help="the student release's git URL")
    parser.add_argument("--branch", default="main")
    parser.add_argument("--notebook", default=DEFAULT_NOTEBOOK, help="the file to open, relative to the repository")
    parser.add_argument("--folder", default=None, help="the folder in each student's home (default: the repo's name)")
    args = parser.parse_args(argv)
    print(nbgitpuller_link(args.hub, args.repo, branch=args.branch, notebook=args.notebook, folder=args.folder))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
