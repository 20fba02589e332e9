"""The papers' numbers, kept apart from ours.

Every table a chapter compares against is transcribed into ``data/paper_tables/<study>/<name>.csv``
and described (paper, table, caption) in ``data/paper_tables/<study>/sources.csv``. Notebooks load
them with :func:`table`; no paper number is typed into a notebook. :func:`side_by_side` puts our
per-seed measurements beside the paper's values, with the budget and seeds that produced ours.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import pandas as pd

from navlab.paths import data_path

SOURCE_COLUMNS = ("table", "paper", "paper_table", "caption", "notes")


def _study_dir(study: str) -> Path:
    root = data_path("paper_tables")
    path = root / study
    if not path.is_dir():
        known = sorted(p.name for p in root.iterdir() if p.is_dir())
        raise KeyError(f"no paper tables for study {study!r}; known studies: {', '.join(known)}")
    return path


def studies() -> list[str]:
    """The studies that have paper tables."""
    return sorted(p.name for p in data_path("paper_tables").iterdir() if p.is_dir())


CITATION_KEYS = ("title", "authors", "venue", "year", "doi", "file")


def citation(study: str) -> dict:
    """The study's full citation from ``data/paper_tables/<study>/citation.json``.

    Keys: ``title``, ``authors`` (list; empty when the paper's text names none), ``venue``, ``year``
    (or ``None``), ``doi`` (or ``None``), ``file`` (its full text in the shared papers folder) and
    ``note`` (what the text we have does not give).
    """
    import json

    path = _study_dir(study) / "citation.json"
    if not path.exists():
        raise FileNotFoundError(f"study {study!r} has no citation.json in {path.parent}")
    data = json.loads(path.read_text())
    missing = [k for k in CITATION_KEYS if k not in data]
    if missing:
        raise ValueError(f"{path} lacks the keys {', '.join(missing)}")
    return data


def citation_text(study: str) -> str:
    """One line: ``Authors (year). *Title*. Venue. doi:...`` with what the paper does not give said so."""
    c = citation(study)
    authors = ", ".join(c["authors"]) if c["authors"] else "authors not named in the text"
    year = c["year"] if c["year"] is not None else "year not given"
    doi = f" doi:{c['doi']}" if c["doi"] else ""
    return f"{authors} ({year}). {c['title']}. {c['venue']}.{doi}"


def sources(study: str) -> pd.DataFrame:
    """The sources file of ``study``: one row per table with paper, table number and caption."""
    frame = pd.read_csv(_study_dir(study) / "sources.csv", dtype=str).fillna("")
    missing = [c for c in SOURCE_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"sources.csv of {study!r} lacks columns {missing}")
    return frame


def table(study: str, name: str) -> pd.DataFrame:
    """Load the paper table ``name`` of ``study`` (e.g. ``table("tu_juang_2023", "table2")``).

    The returned frame carries its provenance in ``frame.attrs`` (``paper``, ``paper_table``,
    ``caption``), so anything that shows it can label it as the paper's.
    """
    folder = _study_dir(study)
    path = folder / f"{name}.csv"
    if not path.exists():
        known = sorted(p.stem for p in folder.glob("*.csv") if p.stem != "sources")
        raise KeyError(f"study {study!r} has no table {name!r}; it has: {', '.join(known)}")
    src = sources(study)
    row = src[src["table"] == name]
    if row.empty:
        raise ValueError(f"{path} is not described in {folder / 'sources.csv'}")
    frame = pd.read_csv(path, comment="#")
    frame.attrs.update(row.iloc[0].to_dict())
    return frame


def side_by_side(
    ours: pd.DataFrame,
    paper: pd.DataFrame,
    *,
    keys: Sequence[str],
    metrics: Iterable[str],
    budget: str,
    seeds: Sequence[int],
    paper_only: Iterable[str] = (),
    paper_label: str | None = None,
) -> pd.DataFrame:
    """Our values (mean ± std over seeds) beside the paper's.

    Args:
        ours: one row per seed and key, e.g. columns ``algorithm, seed, path_length``.
        paper: the paper's table in long form, with the same ``keys`` columns and one column per
            metric (as loaded by :func:`table`).
        keys: columns identifying a row (e.g. ``["map", "algorithm"]``).
        metrics: the metric columns to compare.
        budget, seeds: recorded in the output so the table says what produced it.
        paper_only: paper columns shown although we measure nothing comparable (e.g. the paper's
            exploration time in minutes of animation), so the reader sees them labelled.
        paper_label: how the paper is named in column headers (default: ``paper.attrs["paper"]``).

    Returns:
        One row per key with, for each metric ``m``: ``m (ours, mean)``, ``m (ours, std)``,
        ``m (paper: <label>)``; plus ``budget`` and ``seeds``.
    """
    metrics = list(metrics)
    keys = list(keys)
    label = paper_label or paper.attrs.get("paper_table") or "paper"
    grouped = ours.groupby(keys, sort=False)[metrics]
    mean = grouped.mean().add_suffix(" (ours, mean)")
    std = grouped.std(ddof=0).add_suffix(" (ours, std)")
    paper_only = [c for c in paper_only if c in paper.columns]
    cols = [c for c in metrics if c in paper.columns] + paper_only
    theirs = paper.set_index(keys)[cols].add_suffix(f" (paper: {label})")
    out = mean.join(std).join(theirs, how="left")
    ordered = []
    for m in metrics:
        ordered += [f"{m} (ours, mean)", f"{m} (ours, std)"]
        if m in cols:
            ordered.append(f"{m} (paper: {label})")
    ordered += [f"{c} (paper: {label})" for c in paper_only]
    out = out[ordered].reset_index()
    out["budget"] = budget
    out["seeds"] = f"{len(seeds)} ({min(seeds)}–{max(seeds)})" if len(seeds) else "0"
    return out
