#!/usr/bin/python3
"""Rebuilds a database from our OMPL .log files with OMPL's own parser and compares it with ours.

Usage: ompl_db_compare.py OMPL_BENCHMARK_STATISTICS RESULT_FOLDER

OMPL_BENCHMARK_STATISTICS is Debian's /usr/bin/ompl_benchmark_statistics (package ompl-demos),
run unchanged on RESULT_FOLDER/logs/*.log. Its experiments, plannerConfigs, enums and runs tables
must hold the same columns, rows and values as RESULT_FOLDER/results.db (reals to the 12
significant digits the .log carries). OMPL's parser numbers experiments in the order of the logs
it is given, so the logs are passed in the order of our experiments table (each log's first line
names its experiment on its second line). Exit 0 when they agree, 1 with every difference listed.
"""
import glob
import math
import os
import sqlite3
import subprocess
import sys
import tempfile


def rows(db, table):
    con = sqlite3.connect(db)
    cur = con.execute(f'SELECT * FROM "{table}" ORDER BY id' if table != "enums"
                      else 'SELECT * FROM enums ORDER BY name, value')
    names = [d[0] for d in cur.description]
    out = [dict(zip(names, r)) for r in cur.fetchall()]
    con.close()
    return set(names), out


def experiment_order(db, logs):
    """The logs in the order of db's experiments (by id); a log naming no experiment of db last."""
    con = sqlite3.connect(db)
    ids = {name: i for i, name in con.execute("SELECT id, name FROM experiments")}
    con.close()

    def key(log):
        name = None
        with open(log, encoding="utf-8") as f:
            for line in f:  # "<tool> version X", then "Experiment NAME"
                if line.startswith("Experiment "):
                    name = line[len("Experiment "):].strip()
                    break
        return (ids.get(name, len(ids) + 1), log)

    return sorted(logs, key=key)


def same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        if a is None or b is None:
            return a is b
        return math.isclose(float(a), float(b), rel_tol=1e-10, abs_tol=1e-12)
    return a == b


def main():
    tool, folder = sys.argv[1], sys.argv[2]
    logs = sorted(glob.glob(os.path.join(folder, "logs", "*.log")))
    if not logs:
        print(f"no .log files in {folder}/logs")
        return 1
    ours = os.path.join(folder, "results.db")
    logs = experiment_order(ours, logs)
    with tempfile.TemporaryDirectory() as tmp:
        rebuilt = os.path.join(tmp, "ompl.db")
        subprocess.run([tool, *logs, "-d", rebuilt], check=True, stdout=subprocess.DEVNULL)
        problems = []
        counts = {}
        for table in ["experiments", "plannerConfigs", "enums", "runs"]:
            cols_o, rows_o = rows(rebuilt, table)
            cols_b, rows_b = rows(ours, table)
            counts[table] = len(rows_b)
            if cols_o != cols_b:
                problems.append(f"{table}: columns only in OMPL's {sorted(cols_o - cols_b)}, "
                                f"only in ours {sorted(cols_b - cols_o)}")
            if len(rows_o) != len(rows_b):
                problems.append(f"{table}: {len(rows_o)} rows in OMPL's, {len(rows_b)} in ours")
            for i, (ro, rb) in enumerate(zip(rows_o, rows_b)):
                for c in sorted(cols_o & cols_b):
                    if not same(ro[c], rb[c]):
                        problems.append(f"{table} row {i + 1} column {c}: OMPL's {ro[c]!r}, "
                                        f"ours {rb[c]!r}")
        for p in problems[:50]:
            print(p)
        if problems:
            print(f"{len(problems)} differences")
            return 1
        print("same rows and values: " + ", ".join(f"{t} {n}" for t, n in counts.items()))
        return 0


if __name__ == "__main__":
    sys.exit(main())
