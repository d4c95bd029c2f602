"""scripts/bench_report.py: the batch and real-time rows of the `make bench` summary, from
JSON of bench-batch's and bench-sil's shape."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_report", ROOT / "scripts" / "bench_report.py")
bench_report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_report)


def case(n, mode, median):
    return {"n": n, "mode": mode, "median_rtf": median}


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


def rt(missed_rate):
    return {"median_missed_rate": missed_rate, "median_agent_jitter_p50_us": 30, "median_agent_jitter_p99_us": 400,
            "median_worst_jitter_max_us": 9000, "median_max_pos_err": 70, "median_max_sum_drift": 700}


def test_real_time_rows_name_the_policy_and_report_the_timer_floor():
    doc = {"realtime": rt(0.0051), "realtime_rt_priority": rt(0.005),
           "realtime_floor": {"normal": {"median_missed_rate": 0.0043}, "default": {"median_missed_rate": 0.004}}}
    rows = bench_report.rows_sil(doc)
    got = [(what, measured, target, met) for _, what, measured, target, met in rows]
    normal = got.index(("real-time n=10 normal priority missed periods", "0.51 %", "<= 0.5 %", False))
    assert got[normal + 1] == ("  its floor: 11 idle 1 kHz tasks, missed periods", "0.43 %", "report", None)
    fifo = got.index(("real-time n=10 SCHED_FIFO (default) missed periods", "0.50 %", "<= 0.5 %", True))
    assert got[fifo + 1] == ("  its floor: 11 idle 1 kHz tasks, missed periods", "0.40 %", "report", None)


def test_real_time_rows_without_a_floor():
    rows = bench_report.rows_sil({"realtime": rt(0.004)})
    assert not any("floor" in what for _, what, *_ in rows)


def probe(alone, together):
    return {"cpus": [0, 1], "alone_ns": {"0": alone[0], "1": alone[1]},
            "together_ns": {"0": together[0], "1": together[1]}}


def test_cpu_probe_rows_per_label_in_cpu_order():
    doc = {"start": probe((19.5, 33.1), (36.8, 37.0)), "end": probe((20.04, 19.96), (20.0, 20.1))}
    # the probes' order, not the labels' alphabetical one
    rows = bench_report.rows_cpus(doc)
    assert [(what, measured, target, met) for _, what, measured, target, met in rows] == [
        ("machine (start): core step alone per CPU (ns)", "19.5 / 33.1", "report", None),
        ("machine (start): every CPU busy at once (ns)", "36.8 / 37.0", "report", None),
        ("machine (end): core step alone per CPU (ns)", "20.0 / 20.0", "report", None),
        ("machine (end): every CPU busy at once (ns)", "20.0 / 20.1", "report", None),
    ]


def test_cpu_probe_rows_without_the_file_or_with_one_label():
    assert bench_report.rows_cpus(None) == []
    rows = bench_report.rows_cpus({"after-bench-sil": probe((20, 20), (20, 20))})
    assert [what for _, what, *_ in rows] == ["machine (after-bench-sil): core step alone per CPU (ns)",
                                              "machine (after-bench-sil): every CPU busy at once (ns)"]


def test_help_and_stray_arguments_write_nothing(tmp_path, monkeypatch, capsys):
    # `scripts/bench_report.py --help` printed the report and replaced build/bench/bench.json
    monkeypatch.setattr(bench_report, "BENCH", tmp_path / "bench")
    assert bench_report.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: bench_report.py") and "bench.json" in out
    assert bench_report.main(["-h"]) == 0
    assert bench_report.main(["--bogus"]) == 2
    assert "unexpected argument '--bogus'" in capsys.readouterr().err
    assert not (tmp_path / "bench").exists()
    assert bench_report.main([]) == 0
    assert (tmp_path / "bench" / "bench.json").is_file()
