"""The committed paper-scale report (``docs/report/``, ``make report``) is current: built at ``full`` from the
shipped agents only (``navlab report --budget full --no-train``), and no chapter's shipped full-budget agent
records changed since (their hashes, :func:`navlab.pretrained.shipped_records_hash`, are in its report.json)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from navlab.experiments import available
from navlab.report import stale_chapters

REPORT = Path(__file__).resolve().parents[1] / "docs" / "report"


def test_committed_report_is_the_full_budget_one_built_without_training():
    index = json.loads((REPORT / "report.json").read_text())
    assert index["budget"] == "full" and index["trained_for_report"] is False
    md, page = (REPORT / "report.md").read_text(), (REPORT / "report.html").read_text()
    assert "navlab report --budget full --no-train" in md
    for name in available():
        assert f"## {name}: " in md and f"id='{name}'" in page, name
        entry = index["chapters"][name]
        assert entry["ran"] or f"**Not run at full:**" in md
    for link in re.findall(r"\]\(([^)]+)\)", md):
        assert (REPORT / link).exists(), link


def test_committed_report_is_not_older_than_the_shipped_agents():
    index = json.loads((REPORT / "report.json").read_text())
    stale = stale_chapters(index, "full")
    assert not stale, (f"docs/report/ was built before the shipped full agents of {', '.join(stale)} changed: "
                       "run `make report` and commit docs/report/")
