"""scoe_analysis.certify_table with the sealed split's halves (issue 33)."""
import json
import os

from scoe_analysis import certify_table


def report(sealed, training):
    """A certify.json with the split: success rates of each half, 1,000 each."""
    dist = {"cvar1": -100.0, "cvar5": -50.0}
    halves = {name: {"scenarios": 1000, "successes": round(1000 * rate),
                     "failed": 1000 - round(1000 * rate), "success_rate": rate}
              for name, rate in (("sealed", sealed), ("training", training))}
    total = (sealed + training) / 2
    return {"success_rate": total, "failed": round(2000 * (1 - total)),
            "score": dist, "gap": dist, "split": halves}


def write(root, arm, seed, r):
    path = os.path.join(root, arm, f"seed={seed}")
    os.makedirs(path)
    with open(os.path.join(path, "certify.json"), "w") as f:
        json.dump(r, f)
    with open(os.path.join(path, "summary.txt"), "w") as f:
        f.write(f"seed {seed}\n")


def test_both_halves_and_the_gap_per_agent_and_per_arm(tmp_path, capsys):
    for seed, (s, t) in enumerate([(0.95, 0.96), (0.94, 0.96), (0.96, 0.97)], 1):
        write(tmp_path, "robust", seed, report(s, t))
    for seed, (s, t) in enumerate([(0.99, 0.995), (0.98, 0.99), (0.985, 0.99)], 1):
        write(tmp_path, "cex", seed, report(s, t))
    assert certify_table.main(["certify_table", f"robust={tmp_path}/robust",
                               f"cex={tmp_path}/cex"]) == 0
    out = capsys.readouterr().out
    assert "| cex, seed 1 | 99.00% | 10 | 99.50% | 5 | +0.50 |" in out
    assert "| robust, seed 2 | 94.00% | 60 | 96.00% | 40 | +2.00 |" in out
    # The comparison has the split's rows: cex's sealed-half mean is 98.5%.
    row = [l for l in out.splitlines() if l.startswith("| sealed-half success, %")]
    assert len(row) == 1 and "98.5 ± 0.5" in row[0] and "95.0 ± 1.0" in row[0]
    gap = [l for l in out.splitlines() if l.startswith("| generalisation gap")]
    assert len(gap) == 1 and "0.7 ± 0.3" in gap[0]


def test_reports_without_the_split_keep_their_tables(tmp_path, capsys):
    r = report(0.9, 0.9)
    del r["split"]
    write(tmp_path, "a", 1, r)
    write(tmp_path, "b", 1, dict(r))
    assert certify_table.main(["certify_table", f"a={tmp_path}/a",
                               f"b={tmp_path}/b"]) == 0
    out = capsys.readouterr().out
    assert "sealed" not in out and "generalisation" not in out
