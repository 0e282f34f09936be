#!/usr/bin/env python3
"""A finished run's records with only some of its gauges, for `dfibsph gauges`.

    scripts/gauge-subset.py RUN_DIR OUT_DIR DISTANCES

Writes OUT_DIR (created; files in it replaced) as a copy of RUN_DIR's
case.resolved.toml, gauges.csv, forces.csv, probes.csv and summary.json that keeps,
besides `above_cylinder`, only the gauges named `left_DDD` and `right_DDD` for each
distance DDD of the comma-separated DISTANCES (as the rows of gauges name them, e.g.
`012,018,030` for the gauges 12, 18 and 30 D from the body). `dfibsph gauges OUT_DIR`
then separates the reflection from those gauges alone: three gauges a side, or a row,
taken from a run that recorded many. Each file is written beside its final name and
renamed into place.
"""
import csv
import os
import re
import shutil
import sys


def keep_gauges(text, keep):
    """case.resolved.toml text with the [[gauges]] tables not named in `keep` left out."""
    parts = re.split(r"(?=^\[\[gauges\]\]\n)", text, flags=re.M)
    out = [parts[0]]
    for part in parts[1:]:
        m = re.match(r'\[\[gauges\]\]\nname = "([^"]+)"\nx = [^\n]+\n', part)
        if m is None:
            sys.exit("case.resolved.toml: a [[gauges]] table is not name, then x")
        if m.group(1) in keep:
            out.append(part[: m.end()])
        out.append(part[m.end() :])
    return "".join(out)


def write_atomic(path, write):
    tmp = path + ".part"
    with open(tmp, "w", newline="") as f:
        write(f)
    os.replace(tmp, path)


def main(args):
    if len(args) != 3:
        sys.exit(__doc__.strip().splitlines()[2].strip())
    src, dst, distances = args
    keep = {"above_cylinder"}
    for d in distances.split(","):
        keep |= {f"left_{d}", f"right_{d}"}
    with open(os.path.join(src, "case.resolved.toml")) as f:
        text = keep_gauges(f.read(), keep)
    with open(os.path.join(src, "gauges.csv"), newline="") as f:
        rows = [r for r in csv.reader(f) if r]
    header = rows[0]
    missing = sorted(keep - set(header))
    if missing:
        sys.exit(f"{src}/gauges.csv: no gauge {', '.join(missing)}")
    columns = [i for i, n in enumerate(header) if i == 0 or n in keep]
    os.makedirs(dst, exist_ok=True)
    for name in ["forces.csv", "probes.csv", "summary.json"]:
        if os.path.exists(os.path.join(src, name)):
            shutil.copyfile(os.path.join(src, name), os.path.join(dst, name) + ".part")
            os.replace(os.path.join(dst, name) + ".part", os.path.join(dst, name))
    write_atomic(os.path.join(dst, "case.resolved.toml"), lambda f: f.write(text))
    write_atomic(
        os.path.join(dst, "gauges.csv"),
        lambda f: csv.writer(f, lineterminator="\n").writerows(
            [r[i] for i in columns] for r in rows
        ),
    )


if __name__ == "__main__":
    main(sys.argv[1:])
