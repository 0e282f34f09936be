"""Reading a study's study.csv, or one run's summary.json, for the scripts that compare
studies."""
import csv
import json
import math
import os

ABOVE_BODY_GAUGE = "above_cylinder"


def rows(path):
    """The finished rows of a study (its directory, or its study.csv), by case name; or
    the one row of a run directory (one that holds summary.json and no study.csv)."""
    path = path.rstrip("/")
    if not path.endswith(".csv"):
        if not os.path.exists(path + "/study.csv") and os.path.exists(path + "/summary.json"):
            return run_row(path)
        path = path + "/study.csv"
    with open(path) as f:
        return {r["case"]: r for r in csv.DictReader(f) if r["status"] == "ok"}


def run_row(run_dir):
    """A run's study quantities as a study.csv row, from its summary.json: the first
    body's cd_rms, cl_rms, cl_mean and, where the run has the gauge a `[layout]` names
    above_cylinder, its eta_rms, with their standard errors."""
    with open(run_dir + "/summary.json") as f:
        s = json.load(f)
    body = s["bodies"][0]
    row = {"case": s["case"]}
    for q in ("cd_rms", "cl_rms", "cl_mean"):
        row[q] = body[q]
        row[q + "_se"] = body[q + "_standard_error"]
    gauges = s.get("gauges", [])
    above = [g for g in gauges if g["name"] == ABOVE_BODY_GAUGE]
    if above:
        row["eta_rms"] = above[0]["eta_rms"]
        row["eta_rms_se"] = above[0]["eta_rms_standard_error"]
    return {row["case"]: row}


def num(row, key):
    """A column as a number, NaN where the row leaves it empty or lacks it."""
    v = row.get(key, "")
    return float(v) if v not in ("", None) else math.nan
