"""Rewrites the marked tables of Markdown files from their commands.

A table is marked with the command that prints it (experiments/README.md,
"Tables and commands"):

    <!-- table: arms_table random=results:mode=random scoe=results:mode=scoe -->
    | ... the command's output ... |
    <!-- /table -->

(`table N of:` for the N-th of the tables the command prints, tables being
separated by blank lines). Each command is a module of scoe_analysis and
its arguments, run from the file's folder. The file is rewritten only when
every one of its commands succeeded; a command that fails stops the run
with its error and leaves that file as it was. A new block can hold any
placeholder line until its first run. The `analysis` test
(analysis/tests/test_tables.py) checks that every block equals its output.

Usage: python3 -m scoe_analysis.regen_tables FILE.md [FILE.md ...]
"""
import os
import re
import shlex
import subprocess
import sys

# A marked block; its content may be empty (a block written before its
# command has anything to print).
BLOCK = re.compile(r"^<!-- table(?: (\d+) of)?: (.*?) -->\n(?:(.*?)\n)??<!-- /table -->$",
                   re.S | re.M)
BY_HAND = re.compile(r"^<!-- table by hand: (.*?) -->\n(.*?)\n<!-- /table -->$", re.S | re.M)


class CommandError(Exception):
    pass


def run_command(directory, cmd):
    """The whole output of one marked command (module and arguments)."""
    module, *args = shlex.split(" ".join(cmd.split()))
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.environ.get("PYTHONPATH")
    env = dict(os.environ, PYTHONPATH=here + (os.pathsep + path if path else ""),
               MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, "-m", f"scoe_analysis.{module}", *args],
                       cwd=directory, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise CommandError(f"{cmd}: exit {r.returncode}: {r.stderr.strip()}")
    return r.stdout.strip("\n")


def table_of(output, n):
    """The command's N-th table (1-based; 0: its whole output)."""
    if not n:
        return output
    tables = output.split("\n\n")
    if n > len(tables):
        raise CommandError(f"asked for table {n}, the command prints {len(tables)}")
    return tables[n - 1]


def regenerate(text, directory):
    """`text` with every marked block replaced by its command's output."""
    outputs = {}

    def replace(m):
        n, cmd = int(m.group(1) or 0), m.group(2)
        head = m.group(0)[:m.group(0).index(" -->\n") + 5]
        key = " ".join(cmd.split())
        if key not in outputs:
            outputs[key] = run_command(directory, cmd)
        return f"{head}{table_of(outputs[key], n)}\n<!-- /table -->"

    return BLOCK.sub(replace, text)


def main(argv):
    if not argv or any(a.startswith("-") for a in argv):
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    for path in argv:
        with open(path) as f:
            text = f.read()
        try:
            new = regenerate(text, os.path.dirname(os.path.abspath(path)))
        except CommandError as e:
            print(f"{path}: {e}", file=sys.stderr)
            return 1
        if new != text:
            with open(path + ".part", "w") as f:
                f.write(new)
            os.replace(path + ".part", path)
            print(f"{path}: rewritten")
        else:
            print(f"{path}: unchanged")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
