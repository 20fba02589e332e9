"""`navlab report` counts the two kinds of undetermined apart (and the yes that hold by construction)."""

import re

import pandas as pd

from navlab import claims as C
from navlab.report import ChapterSection, render_html, render_markdown


def _section():
    # OLD report: one "undetermined" count per chapter; inside-the-noise and underpowered verdicts were not told
    # apart, and a fact true by construction was a plain "yes"
    rows = [C.claim("a > b", "p", "o", C.rate_greater(6, 10, 5, 10, paper=(0.9333, 0.6333))),   # underpowered
            C.claim("c > d", "p", "o", C.rate_greater(60, 100, 55, 100, paper=(0.9333, 0.6333))),  # inside the noise
            C.claim("e > f", "p", "o", C.greater([1.0], [2.0])),                                 # underpowered
            C.claim("g < h", "p", "o", C.below([1.4, 1.7], 1.5)),                                # inside the noise
            C.claim("i", "p", "o", C.undetermined("rule: r; not measurable here")),             # neither
            C.claim("j", "p", "o", C.by_construction("5 pings of 30 ms")),                      # yes, by construction
            C.claim("k", "p", "o", C.greater([10, 11, 12], [5, 6, 7]))]                        # yes
    table = C.claims_table(rows)
    # what the report reads back: claims.csv as strings
    table = pd.read_csv(pd.io.common.StringIO(table.to_csv(index=False)), dtype=str).fillna("")
    return ChapterSection("ch99", "A study", "Someone (2020). A paper.", "", table, {"budget": "smoke"})


def test_section_counts_the_kinds_of_undetermined():
    s = _section()
    assert s.counts() == {"yes": 2, "partly": 0, "no": 0, "undetermined": 5}
    assert s.why_counts() == {C.INSIDE_NOISE: 2, C.UNDERPOWERED: 2, C.BY_CONSTRUCTION: 1}


def test_summary_tables_show_the_counts_apart():
    s = _section()
    page = render_html([s], "smoke", 1.0)
    md = render_markdown([s], "smoke", 1.0, {})
    assert "<th>undetermined: inside the noise</th><th>undetermined: underpowered</th><th>yes: by construction</th>" in page
    row = re.search(r"<tr><td>ch99</td>(.*?)</tr>", page).group(1)
    assert re.findall(r"<td>(.*?)</td>", row) == ["A study", "2", "0", "0", "5", "2", "2", "1"]
    assert ("| chapter | study | yes | partly | no | undetermined | undetermined: inside the noise | "
            "undetermined: underpowered | yes: by construction |") in md
    assert "| ch99 | A study | 2 | 0 | 0 | 5 | 2 | 2 | 1 |" in md
    # each claim's verdict names its kind
    assert "**undetermined** (underpowered)" in md and "**undetermined** (inside the noise)" in md
    assert "**yes** (by construction)" in md and "(underpowered)" in page


def test_old_claims_files_without_tags_still_count():
    table = pd.DataFrame([{"claim": "a", "paper": "p", "ours": "o", "holds": "undetermined",
                           "evidence": "rule: r; the intervals overlap"}])
    s = ChapterSection("ch98", "Old", "c", "", table, {})
    assert s.why_counts() == {C.INSIDE_NOISE: 0, C.UNDERPOWERED: 0, C.BY_CONSTRUCTION: 0}
    assert "| ch98 | Old | 0 | 0 | 0 | 1 | 0 | 0 | 0 |" in render_markdown([s], "quick", 1.0, {})
