import subprocess
import sys

from navlab.cli import main


def test_list_names_ch01(capsys):
    assert main(["list"]) == 0
    assert "ch01" in capsys.readouterr().out


def test_unknown_experiment_exits_nonzero(capsys):
    assert main(["run", "ch99"]) == 2
    err = capsys.readouterr().err
    assert "ch99" in err and "ch01" in err


def test_unknown_budget_exits_nonzero(capsys):
    assert main(["run", "ch01", "--budget", "enormous"]) == 2
    err = capsys.readouterr().err
    assert "enormous" in err and "smoke" in err


def test_bad_seeds_exit_nonzero(capsys):
    assert main(["run", "ch01", "--seed", "x"]) == 2


def test_train_without_agents_exits_nonzero(capsys):
    assert main(["train", "ch01", "--budget", "smoke"]) == 2
    assert "no pretrained" in capsys.readouterr().err


def test_console_script_runs_ch01_on_one_map(tmp_path):
    """The installed entry point runs headless and writes CSV and PNG files."""
    out = tmp_path / "res"
    proc = subprocess.run([sys.executable, "-m", "navlab.cli", "run", "ch01", "--budget", "smoke", "--seed", "0",
                           "--out", str(out), "--no-progress"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "summary.csv").exists() and (out / "table2_environment_1.csv").exists()
    assert (out / "paths_cliff_world.png").stat().st_size > 1000


def test_sweep_subcommand_rejects_unknown(capsys):
    assert main(["sweep", "ch01", "--budget", "smoke"]) == 2
    assert "no sweep" in capsys.readouterr().err
    assert main(["sweep", "ch99"]) == 2
    assert main(["sweep", "ch04", "--budget", "enormous"]) == 2
    assert "enormous" in capsys.readouterr().err


def test_n_jobs_only_where_supported(capsys):
    assert main(["run", "ch01", "--budget", "smoke", "--n-jobs", "2"]) == 2
    assert "n-jobs" in capsys.readouterr().err


def test_course_subcommand_hands_over(tmp_path, capsys):
    assert main(["course", "check", "a1_tabular_control", "--build", str(tmp_path)]) == 2
    assert "not built" in capsys.readouterr().err


def test_python_m_navlab_works_like_navlab():
    proc = subprocess.run([sys.executable, "-m", "navlab", "list"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "ch01" in proc.stdout


def test_run_writes_claims_and_meta(tmp_path):
    import json

    import pandas as pd

    assert main(["run", "ch01", "--budget", "smoke", "--seed", "0,1", "--out", str(tmp_path), "--no-progress"]) == 0
    claims = pd.read_csv(tmp_path / "claims.csv")
    assert list(claims.columns) == ["claim", "paper", "ours", "holds", "evidence"]
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["budget"] == "smoke" and meta["seeds"] == [0, 1] and meta["seconds"] > 0 and meta["machine"]["cpus"]


def test_bad_out_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "ch01", "--budget", "smoke", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a folder" in err[0]
    assert main(["report", "--budget", "smoke", "--out", str(blocker)]) == 2
    assert "not a folder" in capsys.readouterr().err
