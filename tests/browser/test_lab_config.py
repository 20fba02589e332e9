"""``make lab`` opens JupyterLab without its news pop-up: the kit's ``jupyter-config/`` (put on
``JUPYTER_CONFIG_PATH`` by the Makefile, beside the user's own config) disables the announcements
plugin and turns off the news feed and the update check. No browser needed; the pop-up itself is
watched in a real browser by ``test_browser_notebooks.py::test_news_popup_is_off_with_the_kits_config``.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from navlab_lab_driver import KIT_JUPYTER_CONFIG, REPO, start_lab

ANNOUNCEMENTS = "@jupyterlab/apputils-extension:announcements"


def test_make_lab_puts_the_kits_jupyter_config_on_the_path():
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    out = subprocess.run(["make", "-n", "-s", "lab"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if "jupyter lab" in ln]
    assert lines, f"`make -n lab` runs no `jupyter lab`:\n{out.stdout}"
    assert f'JUPYTER_CONFIG_PATH="{KIT_JUPYTER_CONFIG}' in lines[-1], lines[-1]


def test_kit_config_files_say_what_they_must():
    page = json.loads((KIT_JUPYTER_CONFIG / "labconfig" / "page_config.json").read_text())
    assert page["disabledExtensions"][ANNOUNCEMENTS] is True
    server = json.loads((KIT_JUPYTER_CONFIG / "jupyter_server_config.json").read_text())
    assert server["LabApp"]["news_url"] is None
    from traitlets.utils.importstring import import_item

    from jupyterlab.handlers.announcements import NeverCheckForUpdate

    assert import_item(server["LabApp"]["check_for_updates_class"]) is NeverCheckForUpdate


@pytest.mark.slow
def test_served_lab_page_has_no_news_with_the_kit_config_and_has_it_without(tmp_path):
    """The real server: with the kit's config the /lab page disables the announcements plugin and the
    news feed, and the update check answers nothing; the same server without it does neither."""
    seen = {}
    for kit in (True, False):
        root = tmp_path / f"root-{kit}"
        root.mkdir()
        server = start_lab(root, tmp_path / f"home-{kit}", kit_config=kit)
        try:
            config = server.page_config()
            seen[kit] = (ANNOUNCEMENTS in config.get("disabledExtensions", []),
                         config.get("news", {}).get("disabled"))
            if kit:
                status, body = server.get("lab/api/update")
                assert status == 200 and json.loads(body)["notification"] is None, body
        finally:
            server.stop()
    assert seen[True] == (True, True), f"with jupyter-config/: (plugin disabled, news disabled) = {seen[True]}"
    assert seen[False] == (False, False), f"control without it: {seen[False]}"
