"""scripts/bench_report.py: the batch rows of the `make bench` summary (targets and the
machine-speed probe's report rows) from a batch.json of bench-batch's shape."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_report", ROOT / "scripts" / "bench_report.py")
bench_report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_report)


def case(n, mode, median, normal=None, normal_runs=15):
    return {"n": n, "mode": mode, "median_rtf": median, "median_rtf_normal_runs": normal,
            "normal_runs": normal_runs}


def by_what(rows):
    return {what: (measured, target, met) for _, what, measured, target, met in rows}


def test_no_batch_json_gives_no_rows():
    assert bench_report.rows_batch(None) == []


def test_targets_compare_the_median_of_every_run():
    doc = {"batch": [case(10, "log", 1999.9), case(10, "nolog", 2000.0), case(100, "log", 150.0),
                     case(1000, "log", 19.99), case(1000, "nolog", 20.0)]}
    rows = by_what(bench_report.rows_batch(doc))
    assert rows["batch n=10 rtf (log)"] == ("2000x", ">= 2000", False)  # rounded for display, not for the test
    assert rows["batch n=10 rtf (nolog)"] == ("2000x", ">= 2000", True)
    assert rows["batch n=100 rtf (log)"] == ("150x", "-", None)  # no target at n = 100
    assert rows["batch n=1000 rtf (log)"][2] is False
    assert rows["batch n=1000 rtf (nolog)"][2] is True


def test_probe_rows_are_reported_never_targets():
    doc = {"batch": [case(10, "log", 1800.0, normal=2100.0, normal_runs=9), case(1000, "log", 19.0, normal=None,
                                                                             normal_runs=0)],
           "probes": {"slow_factor": 1.25, "slow_runs": 36, "runs": 90}}
    rows = by_what(bench_report.rows_batch(doc))
    assert rows["batch runs in a slow episode (probe > 1.25x fastest)"] == ("36 of 90", "report", None)
    assert rows["batch n=10 rtf (log), the other runs only"] == ("2100x", "report", None)
    assert rows["batch n=1000 rtf (log), the other runs only"] == ("none", "report", None)
    # the target row still judges the median over every run
    assert rows["batch n=10 rtf (log)"][2] is False
