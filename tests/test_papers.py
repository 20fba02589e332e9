import pandas as pd
import pytest

from navlab import papers
from navlab.paths import data_path


def test_every_csv_is_described_and_loads():
    for study in papers.studies():
        src = papers.sources(study)
        csvs = sorted(p.stem for p in data_path("paper_tables", study).glob("*.csv") if p.stem != "sources")
        assert sorted(src["table"]) == csvs, f"{study}: sources.csv and the CSV files disagree"
        for name in csvs:
            frame = papers.table(study, name)
            assert len(frame) > 0
            assert frame.attrs["paper"] and frame.attrs["paper_table"]


def test_tu_juang_tables_match_the_paper_text():
    t2 = papers.table("tu_juang_2023", "table2").set_index("algorithm")
    assert t2.loc["q_learning", "path_length"] == 42 and t2.loc["sarsa", "path_length"] == 62
    t3 = papers.table("tu_juang_2023", "table3").set_index("algorithm")
    assert t3.loc["q_learning", "path_length"] == 46 and t3.loc["sarsa", "exploration_time_min"] == 45


def test_unknown_study_or_table_is_named():
    with pytest.raises(KeyError, match="nope"):
        papers.table("nope", "table2")
    with pytest.raises(KeyError, match="table2"):
        papers.table("tu_juang_2023", "table99")


def test_side_by_side_mean_std_and_paper():
    ours = pd.DataFrame({"map": ["environment_1"] * 4, "algorithm": ["sarsa", "sarsa", "q_learning", "q_learning"],
                         "seed": [0, 1, 0, 1], "path_length": [50.0, 54.0, 42.0, 44.0]})
    paper = papers.table("tu_juang_2023", "table2")
    out = papers.side_by_side(ours, paper, keys=["map", "algorithm"], metrics=["path_length"],
                              paper_only=["exploration_time_min"], budget="smoke", seeds=[0, 1]).set_index("algorithm")
    assert out.loc["sarsa", "path_length (ours, mean)"] == 52.0
    assert out.loc["sarsa", "path_length (ours, std)"] == 2.0
    assert out.loc["sarsa", "path_length (paper: Table 2)"] == 62
    assert out.loc["q_learning", "exploration_time_min (paper: Table 2)"] == 15
    assert set(out["budget"]) == {"smoke"}
