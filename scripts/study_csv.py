"""Reading a study's study.csv, for the scripts that compare studies."""
import csv
import math


def rows(path):
    """The finished rows of a study (its directory, or its study.csv), by case name."""
    if not path.endswith(".csv"):
        path = path.rstrip("/") + "/study.csv"
    with open(path) as f:
        return {r["case"]: r for r in csv.DictReader(f) if r["status"] == "ok"}


def num(row, key):
    """A column as a number, NaN where the row leaves it empty or lacks it."""
    v = row.get(key, "")
    return float(v) if v not in ("", None) else math.nan
