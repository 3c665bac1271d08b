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

import pytest

from conftest import SOURCE
from scoe_analysis.regen_tables import BLOCK, BY_HAND, main, run_command, table_of

CHECKED = sorted(glob.glob(os.path.join(SOURCE, "experiments", "*", "README.md"))) + [
    os.path.join(SOURCE, "experiments", "README.md"), os.path.join(SOURCE, "docs", "RESULTS.md")]


def blocks(path):
    with open(path) as f:
        text = f.read()
    return [(int(m.group(1) or 0), " ".join(m.group(2).split()), m.group(3) or "")
            for m in BLOCK.finditer(text)]


TABLES = [(path, n, cmd, block) for path in CHECKED for n, cmd, block in blocks(path)]


@functools.lru_cache(maxsize=None)
def run(directory, cmd):
    return run_command(directory, cmd)


@pytest.mark.parametrize("path, n, cmd, block", TABLES,
                         ids=[f"{os.path.relpath(t[0], SOURCE)}: {t[2][:60]}" for t in TABLES])
def test_table_is_its_commands_output(path, n, cmd, block):
    assert block == table_of(run(os.path.dirname(path), cmd), n)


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


SFL = os.path.join(SOURCE, "experiments", "curricula", "results", "sfl")


def test_regen_tables_rewrites_a_block_with_its_commands_output(tmp_path):
    md = tmp_path / "README.md"
    md.write_text(f"Before.\n\n<!-- table 1 of: certify_table sfl={SFL} -->\nx\n"
                  "<!-- /table -->\n\nAfter.\n")
    assert main([str(md)]) == 0
    text = md.read_text()
    (n, cmd, block), = [(int(m.group(1)), m.group(2), m.group(3)) for m in BLOCK.finditer(text)]
    assert block == table_of(run_command(str(tmp_path), cmd), n)
    assert block.startswith("| agent |") and "sfl, seed 1" in block
    assert text.startswith("Before.\n\n<!-- table 1 of:") and text.endswith("\n\nAfter.\n")
    assert main([str(md)]) == 0 and md.read_text() == text  # a second run: unchanged


def test_regen_tables_fills_empty_blocks_one_by_one(tmp_path):
    # Blocks written before their command prints anything: each is filled
    # with its own table, none swallows the next.
    md = tmp_path / "README.md"
    cmd = f"certify_table sfl={SFL}"
    md.write_text(f"<!-- table 1 of: {cmd} -->\n<!-- /table -->\n\nBetween.\n\n"
                  f"<!-- table: {cmd} -->\n<!-- /table -->\n")
    assert main([str(md)]) == 0
    text = md.read_text()
    got = [(int(m.group(1) or 0), m.group(3)) for m in BLOCK.finditer(text)]
    out = run_command(str(tmp_path), cmd)
    assert got == [(1, table_of(out, 1)), (0, out)]
    assert "\n\nBetween.\n\n" in text


def test_regen_tables_leaves_the_file_as_it_was_when_a_command_fails(tmp_path, capsys):
    md = tmp_path / "README.md"
    good = f"<!-- table 1 of: certify_table sfl={SFL} -->\nx\n<!-- /table -->\n"
    bad = "<!-- table: certify_table sfl=no-such-folder -->\nx\n<!-- /table -->\n"
    md.write_text(good + "\n" + bad)
    assert main([str(md)]) == 1
    assert md.read_text() == good + "\n" + bad
    assert "no-such-folder" in capsys.readouterr().err
    assert not (tmp_path / "README.md.part").exists()
