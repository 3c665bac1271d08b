"""scoe_analysis.summary_table --cost on small fixture results."""
import os

from scoe_analysis import summary_table


def job(root, arm, seed, train, reevaluate, generations):
    path = os.path.join(root, arm, f"seed={seed}")
    os.makedirs(path)
    with open(os.path.join(path, "summary.txt"), "w") as f:
        f.write(f"mode scoe\nseed {seed}\nfinal_success_rate 0.5\nfinal_mean_score 1\n"
                f"final_mean_gap 2\ntrain_seconds {train}\n"
                f"reevaluate_seconds {reevaluate}\ngeneration_seconds {generations}\n"
                "snapshot_seconds 9\n")


def test_cost_is_the_curriculums_work_over_training_per_seed(tmp_path, capsys):
    job(tmp_path, "sfl", 1, 100.0, 90.0, 0.0)
    job(tmp_path, "sfl", 2, 200.0, 260.0, 0.0)
    job(tmp_path, "ga", 1, 300.0, 6.0, 24.0)
    assert summary_table.main(["summary_table", "--cost", f"sfl={tmp_path}/sfl",
                               f"ga={tmp_path}/ga"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("| arm | seeds | training s, median |")
    # sfl: 90/100 and 260/200 (mean 1.1, sd 0.283); medians 150 and 175.
    assert lines[2] == "| sfl | 2 | 150 | 175 | 1.100 ± 0.283 | 0.900 / 1.300 |"
    # ga: scoring and generations together, one seed: no spread.
    assert lines[3] == "| ga | 1 | 300 | 30 | 0.100 | 0.100 |"


def test_cost_without_arms_prints_the_usage(capsys):
    assert summary_table.main(["summary_table", "--cost"]) == 2
    assert "Usage" in capsys.readouterr().err
