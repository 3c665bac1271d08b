"""scoe_analysis.loader: the one folder-name scheme and the arms."""
import os

import pytest

from scoe_analysis import loader


def job(root, name, files=("curve.csv",)):
    path = os.path.join(root, name)
    os.makedirs(path)
    text = {"curve.csv": "episodes,success_rate\n250,0.5\n500,0.75\n",
            "summary.txt": "episodes 500\ntrain_seconds 12.5\n"}
    for f in files:
        with open(os.path.join(path, f), "w") as out:
            out.write(text[f])
    return path


def test_parses_axis_values_in_order():
    labels = loader.parse_run_name("curriculum.replay_fraction=0.25,seed=3")
    assert list(labels.items()) == [("curriculum.replay_fraction", "0.25"), ("seed", "3")]


@pytest.mark.parametrize("name", ["scoe-s3", "scoe-seed3", "seed=1,seed=2", "mode=",
                                  "=scoe", "mode=scoe;seed=1", "mode=a b"])
def test_rejects_a_name_outside_the_scheme(name):
    with pytest.raises(loader.RunNameError, match="key=value"):
        loader.parse_run_name(name)


def test_a_misnamed_job_folder_is_an_error_naming_it(tmp_path):
    job(tmp_path, "mode=scoe,seed=1")
    job(tmp_path, "random-s1")
    with pytest.raises(loader.RunNameError, match="random-s1"):
        loader.job_dirs(str(tmp_path))


def test_folders_that_are_not_jobs_and_files_are_ignored(tmp_path):
    job(tmp_path, "mode=scoe,seed=2")
    os.makedirs(tmp_path / "logs")
    (tmp_path / "sweep.csv").write_text("seed\n")
    assert [l for l, _ in loader.job_dirs(str(tmp_path))] == [{"mode": "scoe", "seed": "2"}]


def test_arm_filters_by_axis_value_and_keys_by_seed(tmp_path):
    job(tmp_path, "mode=scoe,seed=1")
    job(tmp_path, "mode=scoe,seed=2")
    job(tmp_path, "mode=random,seed=1")
    name, files = loader.arm_files(f"sc={tmp_path}:mode=scoe", "curve.csv")
    assert name == "sc" and sorted(files) == [1, 2]
    assert files[2].endswith(os.path.join("mode=scoe,seed=2", "curve.csv"))


def test_an_arm_matching_nothing_is_an_error_naming_it(tmp_path):
    job(tmp_path, "mode=scoe,seed=1")
    with pytest.raises(loader.ArmError, match="arm x: no job directories"):
        loader.arm_files(f"x={tmp_path}:mode=random", "curve.csv")
    with pytest.raises(loader.ArmError, match="not a directory"):
        loader.arm_files(f"x={tmp_path}/none", "curve.csv")


def test_sweep_curves_take_finished_jobs_and_adds(tmp_path):
    job(tmp_path, "ga.mu=10,seed=1", ("curve.csv", "summary.txt"))
    job(tmp_path, "ga.mu=50,seed=1")  # no summary.txt: still running
    other = job(tmp_path / "paired", "mode=scoe,seed=2", ("curve.csv", "summary.txt"))
    runs = loader.sweep_curves(str(tmp_path), "ga.mu", [f"500={other}"])
    assert {v: sorted(s) for v, s in runs.items()} == {10.0: [1], 500.0: [2]}
    assert list(runs[10.0][1]["success_rate"]) == [0.5, 0.75]
    assert runs[500.0][2]["summary"]["train_seconds"].strip() == "12.5"
