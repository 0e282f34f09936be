#!/usr/bin/env python3
"""The first periods of a finished run, as the run of those periods alone: its records
cut where the shorter run would have ended, in a run directory that `dfibsph summarise`
then analyses by the shorter case's window.

    scripts/first-periods.py FULL_RUN SHORT_RUN

FULL_RUN is a finished run directory (case.resolved.toml, summary.json, forces.csv,
gauges.csv, probes.csv). SHORT_RUN holds the case.resolved.toml of the same case with a
shorter run (fewer periods, its own analysis window), as `dfibsph run` or `dfibsph study`
writes it when the run starts. The two cases must differ only in the run's length, its
analysis window, the start of its snapshots, the step estimate and the description: a
step does not depend on when the run ends, so the shorter run's records are the first
rows of the longer one's, byte for byte, up to and including the sample at its end
time (the sample taken at the first step at or past it, as the runner ends there).

The script copies those rows into SHORT_RUN, writes a summary.json whose run statistics
it cannot know as such (steps 0, no wall time, no speed; the simulated time is that of
the last row kept; the counts of particles that left or were captured are the full
run's, which must be 0), and runs `dfibsph summarise SHORT_RUN` ($DFIBSPH_BIN, else
`dfibsph` on the PATH) for the analysis.
"""
import json
import os
import subprocess
import sys
import tomllib

# the keys of the resolved case that a shorter run of the same case may change
MAY_DIFFER = {
    ("case", "description"),
    ("run", "end_time"),
    ("run", "periods"),
    ("run", "analysis_periods"),
    ("run", "snapshot_start"),
    ("derived", "steps_estimate"),
}


def flatten(table, prefix=()):
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(flatten(value, prefix + (key,)))
        else:
            out[prefix + (key,)] = value
    return out


def check_same_case(full, short):
    """Exit with the first key, other than those of MAY_DIFFER, that differs."""
    a, b = flatten(full), flatten(short)
    for key in sorted(set(a) | set(b)):
        if key in MAY_DIFFER:
            continue
        if a.get(key) != b.get(key):
            sys.exit(
                f"error: {'.'.join(key)}: {a.get(key)!r} in the full run,"
                f" {b.get(key)!r} in the short one: not the same case"
            )
    if short["run"]["end_time"] > full["run"]["end_time"]:
        sys.exit("error: run.end_time: the short run is longer than the full one")


def write_whole(path, text):
    """Write `text` to `path` through a temporary file, so that no half-written file is
    ever left at `path`."""
    with open(path + ".part", "w") as f:
        f.write(text)
    os.replace(path + ".part", path)


def cut_rows(src, dst, end):
    """Copy the header and the rows up to and including the first with t >= end (as the
    runner's own end test, with its 1e-12 relative tolerance); the last t kept."""
    last, kept = None, []
    with open(src) as f:
        header = f.readline()
        kept.append(header)
        column = header.rstrip("\n").split(",").index("t")
        for line in f:
            last = float(line.split(",")[column])
            kept.append(line)
            if last >= end - 1e-12 * max(end, 1.0):
                break
    write_whole(dst, "".join(kept))
    return last


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    full_dir, short_dir = argv[1], argv[2]
    with open(os.path.join(full_dir, "case.resolved.toml"), "rb") as f:
        full = tomllib.load(f)
    with open(os.path.join(short_dir, "case.resolved.toml"), "rb") as f:
        short = tomllib.load(f)
    check_same_case(full, short)
    end = short["run"]["end_time"]
    with open(os.path.join(full_dir, "summary.json")) as f:
        summary = json.load(f)
    if summary["left_domain"] or summary["captured_by_bodies"]:
        sys.exit("error: the full run lost particles; their count at the cut is not known")
    last = {}
    for name in ("forces.csv", "gauges.csv"):
        last[name] = cut_rows(
            os.path.join(full_dir, name), os.path.join(short_dir, name), end
        )
    if last["forces.csv"] is None or last["forces.csv"] < end - 1e-12 * max(end, 1.0):
        sys.exit(f"error: forces.csv: the full run's records end before t = {end}")
    # probes.csv: line probes per cycle and phase, kept for the cycles the cut keeps
    cut_probes(full_dir, short_dir)
    summary.update(
        steps=0,
        simulated_time=last["forces.csv"],
        wall_seconds=None,
        particle_steps_per_second=None,
    )
    write_whole(os.path.join(short_dir, "summary.json"), json.dumps(summary, indent=2))
    binary = os.environ.get("DFIBSPH_BIN", "dfibsph")
    subprocess.run([binary, "summarise", short_dir], check=True)


def cut_probes(full_dir, short_dir):
    """The line probes' header: the full run must have no rows, since a shorter run
    samples its probes in cycles of its own end (`run.snapshot_start`), which a longer
    run's rows do not hold."""
    src = os.path.join(full_dir, "probes.csv")
    with open(src) as f:
        header, rest = f.readline(), f.read()
    if rest.strip():
        sys.exit(
            "error: probes.csv: the full run has line probes; a cut cannot give the short run's"
        )
    write_whole(os.path.join(short_dir, "probes.csv"), header)


if __name__ == "__main__":
    main(sys.argv)
