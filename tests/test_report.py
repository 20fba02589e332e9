"""`navlab report`: one self-contained page covering every registered chapter."""

import re

from navlab.cli import main
from navlab.experiments import available
from navlab.papers import citation_text


def test_report_at_smoke_covers_every_chapter(tmp_path):
    results, out = tmp_path / "results", tmp_path / "report"
    assert main(["report", "--budget", "smoke", "--out", str(out), "--results", str(results), "--no-progress"]) == 0
    page = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    for name, exp in available().items():
        assert f"id='{name}'" in page and f"## {name}: " in md, name
        assert citation_text(exp.study) in md
        assert (results / name / "smoke" / "claims.csv").exists()
    # self-contained: no link leaves the page, figures are embedded
    assert not re.search(r"(href|src)=['\"](?!data:|#)", page)
    assert "https://" not in page and "http://" not in page
    assert "data:image/png;base64," in page
    assert "rule:" in page and "Smoke budget" in page
    for link in re.findall(r"\]\(([^)]+)\)", md):
        assert (out / link).exists(), link
    # a second build reuses the results instead of rerunning
    assert main(["report", "--budget", "smoke", "--out", str(out), "--results", str(results), "--no-progress",
                 "--only", "ch01"]) == 0
    assert "reused from results/" in (out / "report.md").read_text()


def test_report_rejects_unknown_chapter(capsys):
    assert main(["report", "--budget", "smoke", "--only", "ch99"]) == 2
    assert "ch99" in capsys.readouterr().err
