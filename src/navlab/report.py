"""``navlab report``: one page that answers "what reproduces?" for every registered chapter.

For each chapter the page gives the study's full citation, each claim with the paper's value, ours
with its spread, the verdict and the rule that decided it, the chapter's key figures, and the
budget, seeds, machine and run time of the results behind it. The summary counts the verdicts per chapter
and, apart, the two kinds of ``undetermined`` (*inside the noise*, *underpowered*) and the ``yes`` that hold
*by construction*, read from the tag that ends each claim's evidence (:func:`navlab.claims.why_of`). It is written twice from the same
content: ``report.html`` (self-contained: CSS inline, figures embedded as PNG data, no link outside
the page) and ``report.md`` (figures copied beside it into ``figures/``).

Results are reused from ``results/<chapter>/<budget>/`` (what ``navlab run`` writes by default)
when they are complete (``meta.json`` + ``claims.csv`` at the same budget); what is missing is run
with the chapter's default seeds and saved there first.

``train=False`` (``navlab report --no-train``) flies the kit's **shipped** agents only
(:func:`navlab.pretrained.no_training`): a chapter that would have to train an agent at the budget is
marked *not run at <budget>* with the agent it lacks and the command that trains it, and nothing is
trained. Beside the pages it writes ``report.json``: per chapter, whether it ran, its verdict counts,
and the hash of the agent records it flew (:func:`navlab.pretrained.shipped_records_hash`), which
``tests/test_report_committed.py`` compares with ``data/pretrained/`` so that the committed full report
(``docs/report/``, ``make report``) can never lag behind the shipped agents.
"""

from __future__ import annotations

import base64
import html
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import pandas as pd

from navlab.claims import BY_CONSTRUCTION, HOLDS, INSIDE_NOISE, UNDERPOWERED, why_of
from navlab.experiments.base import Experiment, available, run_experiment
from navlab.fileio import atomic_dir
from navlab.papers import citation, citation_text
from navlab.pretrained import NotShippedError, no_training, shipped_records_hash

#: the summary's extra columns: the two kinds of undetermined, counted apart, and the yes that hold by construction
WHY_COLUMNS = (INSIDE_NOISE, UNDERPOWERED, BY_CONSTRUCTION)
WHY_HEADERS = ("undetermined: inside the noise", "undetermined: underpowered", "yes: by construction")
WHY_NOTE = ("An <em>undetermined</em> verdict is <em>inside the noise</em> when the noise rule could not separate the "
            "values although the sample could have (or nothing is known about power), and <em>underpowered</em> when "
            "the sample is too small to decide: fewer episodes than the paper's own rates need to separate "
            "(the evidence gives the number), or fewer than 2 seeds. A <em>yes: by construction</em> holds by the "
            "construction of the setup and is not a reproduced finding; it is counted among the yes.")
COLOURS = {"yes": "#1a7f37", "partly": "#9a6700", "no": "#cf222e", "undetermined": "#57606a"}


@dataclass
class ChapterSection:
    """What the report shows for one chapter."""

    name: str
    title: str
    citation: str
    citation_note: str
    claims: pd.DataFrame
    meta: dict
    figures: dict[str, Path] = field(default_factory=dict)
    reused: bool = False
    not_run: str = ""  # why the chapter was not run at this budget (``train=False`` and an agent not shipped)
    records_hash: str = ""  # :func:`navlab.pretrained.shipped_records_hash` of the chapter at this budget

    def counts(self) -> dict[str, int]:
        return {h: int((self.claims["holds"] == h).sum()) for h in HOLDS}

    def why_counts(self) -> dict[str, int]:
        """How many ``undetermined`` claims are inside the noise / underpowered, and how many ``yes`` hold by
        construction (read from each row's evidence tag, :func:`navlab.claims.why_of`)."""
        whys = [why_of(h, e) for h, e in zip(self.claims["holds"], self.claims["evidence"])]
        return {w: whys.count(w) for w in WHY_COLUMNS}


def _complete(folder: Path, budget: str) -> bool:
    meta = folder / "meta.json"
    if not (meta.exists() and (folder / "claims.csv").exists()):
        return False
    try:
        return json.loads(meta.read_text()).get("budget") == budget
    except json.JSONDecodeError:
        return False


def chapter_section(exp: Experiment, budget: str, results: str | Path = "results", progress: bool = True,
                    train: bool = True) -> ChapterSection:
    """Load (or run and save) ``exp``'s results at ``budget`` and gather what the report shows.

    With ``train=False`` saved results are reused only when a ``train=False`` run wrote them from the same shipped
    agent records (``shipped_agents.json`` beside them holds their hash); otherwise the chapter is run afresh on
    the shipped agents under :func:`navlab.pretrained.no_training`, and a chapter that lacks one comes back with
    ``not_run`` saying which (its claims table empty)."""
    folder = Path(results) / exp.name / budget
    cit = citation(exp.study)
    records_hash = shipped_records_hash(exp.name, budget)
    marker = folder / "shipped_agents.json"  # written by a train=False run: which shipped records it flew
    if train:
        reused = _complete(folder, budget)
    else:
        try:
            reused = _complete(folder, budget) and json.loads(marker.read_text()).get("records_hash") == records_hash
        except (OSError, json.JSONDecodeError):
            reused = False
    if not reused:
        try:
            if train:
                result = run_experiment(exp, budget, exp.default_seeds(budget), progress=progress)
            else:
                with no_training():
                    result = run_experiment(exp, budget, exp.default_seeds(budget), progress=progress)
        except NotShippedError as err:
            empty = pd.DataFrame(columns=["claim", "paper", "ours", "holds", "evidence"])
            return ChapterSection(exp.name, exp.title, citation_text(exp.study), cit.get("note", ""), empty,
                                  {"budget": budget}, not_run=str(err), records_hash=records_hash)
        finally:
            import matplotlib.pyplot as plt

            plt.close("all")
        result.save(folder)
        if not train:
            marker.write_text(json.dumps({"records_hash": records_hash}) + "\n")
    meta = json.loads((folder / "meta.json").read_text())
    # keep_default_na=False: an "ours" of "n/a" (nothing measured) is text to show, not a missing value
    claims = pd.read_csv(folder / "claims.csv", dtype=str, keep_default_na=False)
    names = list(exp.key_figures) or sorted(meta.get("figures", []))
    figures = {n: folder / f"{n}.png" for n in names if (folder / f"{n}.png").exists()}
    return ChapterSection(exp.name, exp.title, citation_text(exp.study), cit.get("note", ""), claims, meta,
                          figures, reused, records_hash=records_hash)


def report_index(sections: Sequence[ChapterSection], budget: str, train: bool) -> dict:
    """``report.json``: per chapter whether it ran, its verdict counts and the hash of the shipped agent records."""
    return {"budget": budget, "trained_for_report": train,
            "chapters": {s.name: {"ran": not s.not_run, "not_run": s.not_run, "counts": s.counts(),
                                  "why": s.why_counts(), "records_hash": s.records_hash} for s in sections}}


def stale_chapters(index: dict, budget: str | None = None) -> list[str]:
    """Chapters of a written ``report.json`` whose shipped agent records changed since it was built (their
    :func:`navlab.pretrained.shipped_records_hash` differs), or that it lacks; empty when it is current."""
    budget = budget or index.get("budget", "full")
    chapters = index.get("chapters", {})
    out = [name for name in available() if name not in chapters]
    out += [name for name, entry in chapters.items() if entry.get("records_hash") != shipped_records_hash(name, budget)]
    return sorted(set(out))


def build_report(budget: str, out: str | Path = "results/report", results: str | Path = "results",
                 only: Sequence[str] | None = None, progress: bool = True, train: bool = True) -> list[Path]:
    """Write ``report.html``, ``report.md`` (with ``figures/``) and ``report.json`` into ``out``; returns the
    pages' paths. ``train=False``: shipped agents only, nothing trained (see the module docstring)."""
    t0 = time.perf_counter()
    exps = available()
    names = list(only) if only else list(exps)
    sections = [chapter_section(exps[n], budget, results, progress, train=train) for n in names]
    seconds = time.perf_counter() - t0
    out = Path(out)
    with atomic_dir(out) as tmp:
        (tmp / "report.json").write_text(json.dumps(report_index(sections, budget, train), indent=2) + "\n")
        (tmp / "figures").mkdir()
        md_figs: dict[tuple[str, str], str] = {}
        for s in sections:
            for fig, path in s.figures.items():
                rel = f"figures/{s.name}_{fig}.png"
                shutil.copy(path, tmp / rel)
                md_figs[(s.name, fig)] = rel
        command = f"navlab report --budget {budget}" + ("" if train else " --no-train")
        (tmp / "report.html").write_text(render_html(sections, budget, seconds, command))
        (tmp / "report.md").write_text(render_markdown(sections, budget, seconds, md_figs, command))
    return [out / "report.html", out / "report.md"]


def _rule_and_numbers(evidence: str) -> tuple[str, str]:
    """Split an evidence text into its rule (``rule: ...``) and the numbers after the first ``; ``."""
    head, _, rest = evidence.partition("; ")
    if head.startswith("rule:"):
        return head[len("rule:"):].strip(), rest
    return "", evidence


def _run_line(s: ChapterSection) -> str:
    m = s.meta
    mach = m.get("machine", {})
    secs = m.get("seconds")
    secs_text = f"{secs:.1f} s" if isinstance(secs, (int, float)) else "unknown"
    how = "reused from results/" if s.reused else "run for this report"
    return (f"budget {m.get('budget')}, seeds {m.get('seeds')}, run time {secs_text} ({how}, finished "
            f"{m.get('finished', '?')}); machine: {mach.get('cpus')} CPUs, {mach.get('processor')}, "
            f"{mach.get('platform')}, Python {mach.get('python')}, torch {mach.get('torch')}")


def _summary_rows(sections: Sequence[ChapterSection]) -> list[list[str]]:
    budget = lambda s: s.meta.get("budget", "?")  # noqa: E731
    return [[s.name, s.title, *[str(s.counts()[h]) for h in HOLDS], *[str(s.why_counts()[w]) for w in WHY_COLUMNS]]
            if not s.not_run else [s.name, s.title, *[f"not run at {budget(s)}"] * (len(HOLDS) + len(WHY_COLUMNS))]
            for s in sections]


def _why_suffix(holds: str, evidence: str) -> str:
    why = why_of(holds, evidence)
    return f" ({why})" if why else ""


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#1f2328;line-height:1.45}
h1{font-size:1.7em}h2{border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;width:100%;margin:1em 0;font-size:.9em}
th,td{border:1px solid #d0d7de;padding:.35em .5em;vertical-align:top;text-align:left}
th{background:#f6f8fa}.holds{font-weight:600;color:#fff;border-radius:4px;padding:.1em .45em;white-space:nowrap}
.meta{color:#57606a;font-size:.85em}.cite{font-style:italic}.rule{color:#57606a;font-size:.85em}
figure{display:inline-block;margin:.5em;max-width:48%}figure img{max-width:100%;border:1px solid #d0d7de}
figcaption{font-size:.8em;color:#57606a}
"""


def _badge(holds: str) -> str:
    return f'<span class="holds" style="background:{COLOURS.get(holds, "#57606a")}">{html.escape(holds)}</span>'


def render_html(sections: Sequence[ChapterSection], budget: str, seconds: float, command: str | None = None) -> str:
    """The self-contained HTML page."""
    e = html.escape
    command = command or f"navlab report --budget {budget}"
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>navlab reproduction report "
             f"({e(budget)})</title><style>{CSS}</style></head><body>",
             f"<h1>navlab: what reproduces (budget <code>{e(budget)}</code>)</h1>",
             "<p>Each claim of each study is judged on our own run by the rule written beside it. Rules account "
             "for noise: a difference inside the spread over seeds, or inside a binomial 95 % interval, is "
             "<em>undetermined</em>, never <em>yes</em>. Columns marked <em>paper</em> are the paper's own values, "
             "loaded from <code>data/paper_tables/</code>. Our simulators differ from the papers'; "
             "the chapters' notebooks and <code>docs/</code> say how.</p>"]
    if budget == "smoke":
        parts.append("<p><strong>Smoke budget:</strong> tiny training sizes for CI; the verdicts below are not "
                     "evidence about the studies. Build the report at <code>quick</code> or <code>full</code>.</p>")
    parts.append(f"<p>{WHY_NOTE}</p>")
    parts.append("<table><tr><th>chapter</th><th>study</th>" + "".join(f"<th>{h}</th>" for h in HOLDS + WHY_HEADERS)
                 + "</tr>")
    for row in _summary_rows(sections):
        parts.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>")
    parts.append("</table>")
    for s in sections:
        parts.append(f"<h2 id='{e(s.name)}'>{e(s.name)}: {e(s.title)}</h2>")
        parts.append(f"<p class='cite'>{e(s.citation)}</p>")
        if s.citation_note:
            parts.append(f"<p class='meta'>Citation note: {e(s.citation_note)}</p>")
        if s.not_run:
            parts.append(f"<p><strong>Not run at {e(budget)}:</strong> {e(s.not_run)}.</p>")
            continue
        parts.append(f"<p class='meta'>{e(_run_line(s))}</p>")
        parts.append("<table><tr><th>claim</th><th>paper</th><th>ours</th><th>holds</th><th>rule and evidence</th></tr>")
        for _, c in s.claims.iterrows():
            rule, numbers = _rule_and_numbers(c["evidence"])
            parts.append(f"<tr><td>{e(c['claim'])}</td><td>{e(c['paper'])}</td><td>{e(c['ours'])}</td>"
                         f"<td>{_badge(c['holds'])}{e(_why_suffix(c['holds'], c['evidence']))}</td><td><div class='rule'>rule: {e(rule)}</div>{e(numbers)}</td></tr>")
        parts.append("</table>")
        for fig, path in s.figures.items():
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            parts.append(f"<figure><img alt='{e(fig)}' src='data:image/png;base64,{data}'>"
                         f"<figcaption>{e(s.name)}: {e(fig)} (ours)</figcaption></figure>")
    parts.append(f"<p class='meta'>Report built in {seconds:.1f} s by <code>{e(command)}</code> "
                 f"on {time.strftime('%Y-%m-%d %H:%M:%S %Z')}.</p></body></html>")
    return "\n".join(parts) + "\n"


def _md_note(text: str) -> str:
    return text.replace("<em>", "*").replace("</em>", "*")


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(sections: Sequence[ChapterSection], budget: str, seconds: float,
                    figures: dict[tuple[str, str], str], command: str | None = None) -> str:
    """The same content as Markdown (figures as relative image links into ``figures/``)."""
    command = command or f"navlab report --budget {budget}"
    lines = [f"# navlab: what reproduces (budget `{budget}`)", "",
             "Each claim is judged on our own run by the rule beside it; a difference inside the spread over "
             "seeds or inside a binomial 95 % interval is *undetermined*, never *yes*. *paper* columns are the "
             "papers' own values from `data/paper_tables/`.", ""]
    if budget == "smoke":
        lines += ["**Smoke budget:** tiny training sizes for CI; these verdicts are not evidence about the studies.", ""]
    lines += [_md_note(WHY_NOTE), ""]
    lines += ["| chapter | study | " + " | ".join(HOLDS + WHY_HEADERS) + " |",
              "|" + " --- |" * (2 + len(HOLDS) + len(WHY_HEADERS))]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in _summary_rows(sections)]
    for s in sections:
        lines += ["", f"## {s.name}: {s.title}", "", f"*{s.citation}*", ""]
        if s.citation_note:
            lines += [f"Citation note: {s.citation_note}", ""]
        if s.not_run:
            lines += [f"**Not run at {budget}:** {s.not_run}."]
            continue
        lines += [_run_line(s), "", "| claim | paper | ours | holds | rule and evidence |", "| --- | --- | --- | --- | --- |"]
        for _, c in s.claims.iterrows():
            rule, numbers = _rule_and_numbers(c["evidence"])
            lines.append(f"| {_md_cell(c['claim'])} | {_md_cell(c['paper'])} | {_md_cell(c['ours'])} | "
                         f"**{c['holds']}**{_why_suffix(c['holds'], c['evidence'])} | rule: {_md_cell(rule)}; {_md_cell(numbers)} |")
        for fig in s.figures:
            lines += ["", f"![{s.name}: {fig} (ours)]({figures[(s.name, fig)]})"]
    lines += ["", f"Report built in {seconds:.1f} s by `{command}`."]
    return "\n".join(lines) + "\n"
