"""Results directories: one folder per job, named by its axis values.

The one folder-name scheme is the one `scoe sweep` writes: `key=value`
pairs joined by commas (`mode=scoe,seed=3`, `ga.mu=10,seed=1`), each key a
job-spec field. A directory of results holds such job folders (and files,
e.g. sweep.csv, and folders that are not jobs, e.g. logs/, which are
ignored). A job folder (one with a curve.csv or summary.txt) with another
name is an error, so a mis-named run cannot drop out of a table unnoticed.
"""

import csv
import os
import re

import numpy as np

_PAIR = re.compile(r"([A-Za-z_][A-Za-z0-9_.]*)=([A-Za-z0-9._+%-]+)")


class RunNameError(ValueError):
    """A job folder whose name is not `key=value[,key=value...]`."""


def parse_run_name(name):
    """The axis values of a job folder's name, as {key: text}, in order.

    Raises RunNameError naming the folder and the scheme when the name is
    not `key=value` pairs joined by commas, or repeats a key.
    """
    labels = {}
    for part in name.split(","):
        m = _PAIR.fullmatch(part)
        if not m or m.group(1) in labels:
            raise RunNameError(
                f"job folder {name!r} is not named key=value[,key=value...] "
                "(e.g. mode=scoe,seed=3): rename it to the scheme `scoe sweep` writes")
        labels[m.group(1)] = m.group(2)
    return labels


JOB_FILES = ("curve.csv", "summary.txt")


def job_dirs(root):
    """[(labels, path)] of the job folders under root, in sorted name order.

    A job folder is a sub-directory with one of JOB_FILES; its name must
    parse (parse_run_name raises RunNameError, naming it, otherwise).
    """
    if not os.path.isdir(root):
        raise FileNotFoundError(f"{root} is not a directory")
    out = []
    for name in sorted(os.listdir(root)):
        path = os.path.join(root, name)
        if any(os.path.isfile(os.path.join(path, f)) for f in JOB_FILES):
            out.append((parse_run_name(name), path))
    return out


class ArmError(ValueError):
    """An arm NAME=DIR[:FILTER] that is malformed or matches no job."""


def arm_files(spec, filename):
    """The arm NAME=DIR[:FILTER]: its name and {seed: path of filename}.

    DIR holds one folder per job; FILTER is a comma-separated list of
    key=value pairs a job's name must contain. Jobs without the file, or
    without a seed, are skipped; an arm with none raises ArmError naming it.
    """
    name, sep, rest = spec.partition("=")
    if not sep or not name:
        raise ArmError(f"arm {spec!r}: give NAME=DIR[:FILTER]")
    directory, _, flt = rest.partition(":")
    wanted = [tuple(f.split("=", 1)) for f in flt.split(",") if f]
    if not os.path.isdir(directory):
        raise ArmError(f"arm {name}: {directory} is not a directory (give NAME=DIR[:FILTER])")
    files = {}
    for labels, path in job_dirs(directory):
        file = os.path.join(path, filename)
        if "seed" not in labels or not os.path.isfile(file):
            continue
        if any(labels.get(k) != v for k, v in wanted):
            continue
        files[int(labels["seed"])] = file
    if not files:
        raise ArmError(f"arm {name}: no job directories with {filename} in {directory}"
                       f" matching {[f'{k}={v}' for k, v in wanted] or 'anything'}")
    return name, files


def read_rows(path):
    """A CSV file as a list of {column: text}."""
    with open(path) as f:
        return list(csv.DictReader(f))


def read_curve(path):
    """A curve.csv as {column: numpy array}; None when it has no rows."""
    rows = read_rows(path)
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def read_summary(job_dir):
    """A job folder's summary.txt as {key: text}."""
    with open(os.path.join(job_dir, "summary.txt")) as f:
        return dict(line.split(None, 1) for line in f if line.strip())


def runs_by(root, key, filename="curve.csv"):
    """{value of key: {seed: job folder}} of the jobs under root with filename."""
    runs = {}
    for labels, path in job_dirs(root):
        if key in labels and "seed" in labels and os.path.isfile(
                os.path.join(path, filename)):
            runs.setdefault(labels[key], {})[int(labels["seed"])] = path
    return {k: dict(sorted(v.items())) for k, v in runs.items()}


def curves_by(root, key, finished=False):
    """{value of key: {seed: curve}} of the jobs under root (read_curve).

    With finished, only jobs with a summary.txt (a job still running has
    none). Jobs whose curve.csv has no rows are left out.
    """
    out = {}
    for value, jobs in runs_by(root, key, "summary.txt" if finished else "curve.csv").items():
        for seed, path in jobs.items():
            c = read_curve(os.path.join(path, "curve.csv"))
            if c is not None:
                out.setdefault(value, {})[seed] = c
    return out


def seed_of(job_dir):
    """The seed of a job folder, from its name."""
    labels = parse_run_name(os.path.basename(os.path.normpath(job_dir)))
    if "seed" not in labels:
        raise RunNameError(f"job folder {job_dir!r} has no seed=N in its name")
    return int(labels["seed"])


def last_mean(curve, key, last):
    """The mean of a curve's column over its last `last` snapshots."""
    return float(curve[key][-last:].mean())


def sweep_curves(root, axis, adds=()):
    """{float value of axis: {seed: curve}} of the finished jobs under root.

    Each curve has "summary" (read_summary) beside its columns. adds are
    VALUE=JOB_DIR: a job run elsewhere (e.g. the preset's own value, run as
    a paired job) counted at that value, its seed read from its folder name.
    """
    runs = {}
    for labels, path in job_dirs(root):
        if axis not in labels or "seed" not in labels:
            continue
        if not os.path.isfile(os.path.join(path, "summary.txt")):
            continue  # not finished
        c = read_curve(os.path.join(path, "curve.csv"))
        if c is not None:
            c["summary"] = read_summary(path)
            runs.setdefault(float(labels[axis]), {})[int(labels["seed"])] = c
    for add in adds:
        value, path = add.split("=", 1)
        c = read_curve(os.path.join(path, "curve.csv"))
        c["summary"] = read_summary(path)
        runs.setdefault(float(value), {})[seed_of(path)] = c
    return runs


def value_text(v):
    """A numeric axis value as the tables print it (10, 0.25, 1000)."""
    return f"{v:g}"
