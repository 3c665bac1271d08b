"""scoe_analysis.whole_space_figure on small fixture results."""
import json
import os

import pytest

from scoe_analysis import whole_space_figure

HEADER = ("episodes,train_seconds,success_rate,mean_score,whole_space_success_rate,"
          "whole_space_failed\n")


def job(root, arm, seed, curve_rows, final=None):
    path = os.path.join(root, arm, f"seed={seed}")
    os.makedirs(path)
    with open(os.path.join(path, "curve.csv"), "w") as f:
        f.write(HEADER + "".join(curve_rows))
    if final is not None:
        with open(os.path.join(path, "certify.json"), "w") as f:
            json.dump({"model_episodes": 300, "success_rate": final}, f)


@pytest.fixture
def results(tmp_path):
    # Certified during training at 100 and 300 (200 was not: nan), and
    # seed 2 also after the job (its certify.json wins at 300).
    job(tmp_path, "accel", 1, ["0,0,0,0,nan,nan\n", "100,1,0.5,0,0.90,9\n",
                               "200,2,0.6,0,nan,nan\n", "300,3,0.7,0,0.95,5\n"])
    job(tmp_path, "accel", 2, ["0,0,0,0,nan,nan\n", "100,1,0.5,0,0.80,9\n",
                               "300,3,0.7,0,0.90,5\n"], final=0.97)
    # Certified only after the job.
    job(tmp_path, "random", 1, ["300,3,0.7,0\n"], final=0.93)
    job(tmp_path, "random", 2, ["300,3,0.7,0\n"], final=0.95)
    return str(tmp_path)


def test_points_mean_over_seeds(results, tmp_path, capsys):
    out = os.path.join(tmp_path, "ws.png")
    assert whole_space_figure.main(["whole_space_figure", out, f"accel={results}/accel",
                                    f"random={results}/random"]) == 0
    assert os.path.getsize(out) > 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2] == "| accel | 100 | 2 | 85.00 ± 7.07 |"
    assert lines[3] == "| accel | 300 | 2 | 96.00 ± 1.41 |"
    assert lines[4] == "| random | 300 | 2 | 94.00 ± 1.41 |"
    assert len(lines) == 5


def test_dash_prints_the_table_only(results, tmp_path, capsys):
    assert whole_space_figure.main(["whole_space_figure", "-", f"random={results}/random"]) == 0
    assert capsys.readouterr().out.splitlines()[2] == "| random | 300 | 2 | 94.00 ± 1.41 |"
    assert not os.path.exists("-")


def test_an_arm_without_whole_space_points_is_an_error(tmp_path):
    job(tmp_path, "plain", 1, ["300,3,0.7,0\n"])
    with pytest.raises(SystemExit, match="no job has a whole-space success"):
        whole_space_figure.main(["whole_space_figure", os.path.join(tmp_path, "x.png"),
                                 f"plain={tmp_path}/plain"])
