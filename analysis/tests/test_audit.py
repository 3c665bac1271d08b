"""scoe_analysis.audit_table and audit_figure on small fixture results."""
import json
import os

import pytest

from scoe_analysis import audit_figure, audit_table

HEADER = "episodes,model_version,set,score,scenarios,k,spearman,top_overlap\n"


def job(root, arm, seed, rows, worst1=None, members=None, members_file=None):
    path = os.path.join(root, arm, f"seed={seed}")
    os.makedirs(path)
    with open(os.path.join(path, "curve.csv"), "w") as f:
        f.write("episodes,success_rate\n0,0\n")
    with open(os.path.join(path, "audit.csv"), "w") as f:
        f.write(HEADER + "".join(rows))
    if worst1:
        with open(os.path.join(path, "worst1.csv"), "w") as f:
            f.write("episodes,model_version,worst1_scenarios,members,held,share\n")
            f.write("".join(worst1))
    if members:
        with open(os.path.join(path, "certify.json"), "w") as f:
            json.dump({"members": members}, f)
    if members_file:
        with open(os.path.join(path, "members.json"), "w") as f:
            json.dump({"members": members_file}, f)
    return path


def rows(set_name, score, values):
    """Audit rows at episodes 0, 100, 200, 300: (spearman or '', overlap)."""
    return [f"{e},{e // 10},{set_name},{score},40,4,{s},{o}\n"
            for e, (s, o) in zip((0, 100, 200, 300), values)]


@pytest.fixture
def results(tmp_path):
    plr1 = rows("buffer", "pvl", [("", 0.25), ("0.2", 0.5), ("0.4", 0.5), ("0.6", 1.0)])
    plr1 += rows("sample", "pvl", [("0.1", 0.0), ("0.1", 0.0), ("0.3", 0.25), ("0.5", 0.25)])
    plr2 = rows("buffer", "pvl", [("0.0", 0.25), ("0.4", 0.5), ("0.2", 0.5), ("0.8", 0.5)])
    job(tmp_path, "plr", 1, plr1,
        members={"held": 3, "worst1_scenarios": 10, "distinct": 500})
    job(tmp_path, "plr", 2, plr2,
        worst1=["0,0,10,8,1,0.1\n", "300,30,20,250,5,0.25\n"])
    job(tmp_path, "random", 1, rows("sample", "pvl", [("0.5", 0.5)] * 4))
    return str(tmp_path)


def test_table_means_over_seeds_early_and_late(results, capsys):
    assert audit_table.main(["audit_table", f"plr={results}/plr",
                             f"random={results}/random"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # Early = episodes 0 and 100 (at most half of 300), late = 200 and 300.
    # plr buffer pvl, Spearman early: seed 1 mean(0.2) (the empty rho left
    # out) = 0.2, seed 2 mean(0.0, 0.4) = 0.2: 0.2 ± 0; late: seed 1 0.5,
    # seed 2 0.5. Overlap early: 0.375 and 0.375; late: 0.75 and 0.5.
    row = next(l for l in lines if l.startswith("| plr | buffer | pvl |"))
    assert row == ("| plr | buffer | pvl | 2 | +0.200 ± 0.000 | +0.500 ± 0.000 |"
                   " +0.375 ± 0.000 | +0.625 ± 0.177 |")
    # Only seed 1 has sample rows.
    row = next(l for l in lines if l.startswith("| plr | sample | pvl |"))
    assert "+0.100 (1 seed)" in row and "+0.400 (1 seed)" in row
    # No learnability rows in the fixtures.
    row = next(l for l in lines if l.startswith("| plr | buffer | learnability |"))
    assert row.endswith("| – | – | – | – |")
    # Random has no buffer.
    assert not any(l.startswith("| random | buffer") for l in lines)
    # The worst 1%: seed 1 from certify.json (3 of 10), seed 2 the last row of
    # worst1.csv (5 of 20): mean of 30% and 25%. By chance: 500 and 250
    # members of N = 229,765 (neither report names its N): 0.218% and 0.109%.
    row = next(l for l in lines if l.startswith("| plr | 2 |"))
    assert row == "| plr | 2 | 27.50% ± 3.54 | 0.163% | 3 of 10, 5 of 20 |"


def test_a_file_that_is_not_an_audit_is_an_error_naming_it(tmp_path):
    path = os.path.join(tmp_path, "plr", "seed=1")
    os.makedirs(path)
    with open(os.path.join(path, "audit.csv"), "w") as f:
        f.write("episodes,score\n0,1\n")
    with open(os.path.join(path, "curve.csv"), "w") as f:
        f.write("episodes\n0\n")
    with pytest.raises(SystemExit, match="audit.csv: the header is episodes,score"):
        audit_table.main(["audit_table", f"plr={tmp_path}/plr"])


def test_figure_is_drawn(results, tmp_path):
    out = os.path.join(tmp_path, "audit.png")
    assert audit_figure.main(["audit_figure", out, f"plr={results}/plr",
                              f"random={results}/random"]) == 0
    assert os.path.getsize(out) > 10000


def test_mean_curve_leaves_undefined_values_out(results):
    audits, _ = audit_table.load([f"plr={results}/plr"])
    xs, ys = audit_figure.mean_curve(audits["plr"], "buffer", "pvl", "spearman")
    assert list(xs) == [0, 100, 200, 300]
    assert list(ys) == pytest.approx([0.0, 0.3, 0.3, 0.7])


def test_pooled_table_pools_every_audit_after_training_began(results, capsys):
    assert audit_table.main(["audit_table", "--pooled", f"plr={results}/plr",
                             f"random={results}/random"]) == 0
    tables = capsys.readouterr().out.strip("\n").split("\n\n")
    assert len(tables) == 3
    lines = tables[2].splitlines()
    assert lines[0].startswith("| set | score | audits (arms) | mean Spearman ρ |")
    # buffer pvl: plr's seeds only, episodes 100-300: rho 0.2 0.4 0.6 and
    # 0.4 0.2 0.8 (mean 0.433), every one > 0; overlaps 0.5 0.5 1.0 0.5 0.5
    # 0.5 (mean 0.583); k/n = 4/40.
    assert lines[2] == ("| buffer | pvl | 6 (1) | +0.433 | 6 of 6 | 1 of 1 |"
                        " 0.583 | 0.100 |")
    # sample pvl: plr seed 1 (0.1 0.3 0.5) and random (0.5 three times).
    row = next(l for l in lines if l.startswith("| sample | pvl |"))
    assert row == "| sample | pvl | 6 (2) | +0.400 | 6 of 6 | 2 of 2 | 0.333 | 0.100 |"
    # No fixture has learnability or maxmc rows: no row for them.
    assert not any("learnability" in l or "maxmc" in l for l in lines)


def test_without_pooled_there_are_two_tables(results, capsys):
    assert audit_table.main(["audit_table", f"plr={results}/plr",
                             f"random={results}/random"]) == 0
    assert len(capsys.readouterr().out.strip("\n").split("\n\n")) == 2


def test_worst1_share_reads_members_json_beside_certify_json(tmp_path, capsys):
    path = job(tmp_path, "plr", 1, rows("buffer", "pvl", [("0.5", 0.5)] * 4),
               members_file={"held": 2, "worst1_scenarios": 8, "distinct": 40})
    with open(os.path.join(path, "certify.json"), "w") as f:
        json.dump({"failed": 3}, f)  # a report made without --members
    assert audit_table.main(["audit_table", f"plr={tmp_path}/plr"]) == 0
    row = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("| plr | 1 |"))
    assert row == "| plr | 1 | 25.00% | 0.017% | 2 of 8 |"  # 40 of 229,765


def test_chance_share_uses_the_reports_scenario_count(tmp_path, capsys):
    path = job(tmp_path, "ga", 1, rows("buffer", "pvl", [("0.5", 0.5)] * 4),
               worst1=["300,30,20,50,1,0.05\n"])
    with open(os.path.join(path, "certify.json"), "w") as f:
        json.dump({"scenarios": 1000}, f)
    assert audit_table.main(["audit_table", f"ga={tmp_path}/ga"]) == 0
    row = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("| ga | 1 |"))
    assert row == "| ga | 1 | 5.00% | 5.000% | 1 of 20 |"  # 50 members of 1,000
