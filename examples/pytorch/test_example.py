"""The PyTorch example end to end (ctest label `pytorch`): run_example.py as a
user runs it, then what must hold whatever the agent learned: certify covers
the whole space, and the exported ONNX model, played by the project's C++
kernels, gives every suite case the outcome and score the PyTorch network
gives it through scoe_env. Timings are printed, never asserted."""

import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def test_example_end_to_end():
    out = os.environ["SCOE_EXAMPLE_OUT"]
    subprocess.run([sys.executable, os.path.join(HERE, "run_example.py"),
                    "--bin", os.environ["SCOE_BIN_DIR"], "--out", out], check=True)
    summary = json.load(open(os.path.join(out, "summary.json")))
    c = summary["certify"]
    assert c["scenarios"] == 229765
    assert c["successes"] + c["failed"] == c["scenarios"]
    assert c["hardest_rows"] == 100
    # It learned: an untrained network finishes almost none.
    assert c["success_rate"] > 0.5
    for s in summary["suites"]:
        assert s["cases"] == 100
        assert s["torch_agrees"] == s["cases"], s["name"]
        assert s["torch_passed"] == s["passed"], s["name"]
    # 100 random scenarios pass about as often as the whole space does (a
    # binomial standard deviation is at most 5 points).
    random = summary["suites"][-1]
    assert abs(random["passed"] / 100 - c["success_rate"]) < 0.2
