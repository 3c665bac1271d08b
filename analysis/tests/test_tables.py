"""Every table of the experiments' READMEs is regenerated from their results.

A table is marked in its Markdown file:

    <!-- table: arms_table random=results:mode=random scoe=results:mode=scoe -->
    | ... the command's output ... |
    <!-- /table -->

The command is a module of scoe_analysis and its arguments, run from the
file's folder; the block must equal its whole output, byte for byte (or
with `table N of:` its N-th table, tables being separated by blank lines).
A table no command makes (a verdict, a table whose inputs are not
committed) is marked `<!-- table by hand: why -->` instead. In the checked
files every table line is inside a marked block.
"""
import functools
import glob
import os
import re
import shlex
import subprocess
import sys

import pytest

from conftest import ANALYSIS, SOURCE

CHECKED = sorted(glob.glob(os.path.join(SOURCE, "experiments", "*", "README.md"))) + [
    os.path.join(SOURCE, "experiments", "README.md"), os.path.join(SOURCE, "docs", "RESULTS.md")]
BLOCK = re.compile(r"^<!-- table(?: (\d+) of)?: (.*?) -->\n(.*?)\n<!-- /table -->$", re.S | re.M)
BY_HAND = re.compile(r"^<!-- table by hand: (.*?) -->\n(.*?)\n<!-- /table -->$", re.S | re.M)


def blocks(path):
    with open(path) as f:
        text = f.read()
    return [(int(m.group(1) or 0), " ".join(m.group(2).split()), m.group(3))
            for m in BLOCK.finditer(text)]


TABLES = [(path, n, cmd, block) for path in CHECKED for n, cmd, block in blocks(path)]


@functools.lru_cache(maxsize=None)
def run(directory, cmd):
    module, *args = shlex.split(cmd)
    env = dict(os.environ, PYTHONPATH=ANALYSIS)
    r = subprocess.run([sys.executable, "-m", f"scoe_analysis.{module}", *args],
                       cwd=directory, env=env, capture_output=True, text=True)
    assert r.returncode == 0, f"{cmd}: {r.stderr}"
    return r.stdout.strip("\n")


@pytest.mark.parametrize("path, n, cmd, block", TABLES,
                         ids=[f"{os.path.relpath(t[0], SOURCE)}: {t[2][:60]}" for t in TABLES])
def test_table_is_its_commands_output(path, n, cmd, block):
    out = run(os.path.dirname(path), cmd)
    if n:
        out = out.split("\n\n")[n - 1]
    assert block == out


def test_there_are_tables_to_check():
    assert len(TABLES) >= 20
    assert all(os.path.isfile(p) for p in CHECKED)


@pytest.mark.parametrize("path", CHECKED, ids=[os.path.relpath(p, SOURCE) for p in CHECKED])
def test_every_table_is_marked(path):
    with open(path) as f:
        text = f.read()
    for pattern in (BLOCK, BY_HAND):
        text = pattern.sub("", text)
    loose = [line for line in text.splitlines() if line.startswith("|")]
    assert not loose, f"{path}: tables outside a <!-- table: ... --> block: {loose[:2]}"
