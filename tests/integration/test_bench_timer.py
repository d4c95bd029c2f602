"""dat-bench-timer (sil/bench/timer_floor.c), real-time mode's floor in make bench: every
period of every process is accounted for, run or missed, and bad usage is refused."""
import json
import subprocess

from sil_helpers import BIN, child_pids, pause, reaped

TIMER = BIN / "dat-bench-timer"


def run(*args, timeout=30):
    return subprocess.run([str(TIMER), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def test_every_period_is_run_or_missed():
    r = run("--n", 3, "--duration", 0.3, "--rt-priority", 0)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["n"] == 3 and d["policy"] == "SCHED_OTHER"
    assert d["periods"] + d["missed"] == 3 * 300  # 0.3 s at 1 kHz, per process
    assert sum(d["missed_by_stretch"].values()) == d["missed"]
    assert abs(d["missed_rate"] - d["missed"] / 900) < 1e-6  # printed to 6 significant digits
    assert len(d["missed_rate_per_process"]) == 3


def test_a_slower_period_counts_its_own_periods():
    r = run("--n", 1, "--duration", 0.2, "--dt", 0.01, "--rt-priority", 0)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["periods"] + d["missed"] == 20


def test_bad_usage_exits_2_naming_the_option():
    for args, what in ((("--n", "x"), "--n"), (("--n", 0), "--n"), (("--duration", -1), "--duration"),
                       (("--bogus", 1), "--bogus"), (("--n",), "usage"), (("--n", 1.5), "integers")):
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert what in r.stderr, (args, r.stderr)
        assert r.stdout == ""


def stalled(duration: float, at: float, stall: float) -> dict:
    """dat-bench-timer with one process, stopped (SIGSTOP) `at` s after it forks
    for `stall` s; its JSON."""
    import time
    p = subprocess.Popen([str(TIMER), "--n", "1", "--duration", str(duration), "--rt-priority", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with reaped(p):
        child = None
        for _ in range(400):  # its one child, once forked
            kids = child_pids(p.pid)
            if kids:
                child = kids[0]
                break
            time.sleep(0.005)
        assert child is not None, "dat-bench-timer forked no process"
        time.sleep(at)
        pause(child, stall)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    return json.loads(out)


def test_a_stall_lands_in_the_longest_stretch_bin():
    # stop the timer process for 0.2 s: one stretch of about 200 missed periods (dtp_stretch_bin)
    d = stalled(1.5, 0.3, 0.2)
    assert d["periods"] + d["missed"] == 1500
    assert d["missed_by_stretch"][">=50"] >= 150, d
    assert d["max_late_us"] >= 150000, d


def test_a_stall_across_the_end_counts_only_the_duration():
    """The process stopped over the end of its 0.5 s (from 0.4 s for 0.3 s): its
    last timerfd read returns about 300 expirations, of which only about 100 are
    in the duration. It counted all of them (600 periods of 500; 901 of 900 under
    ASan, where the last read is often late by one)."""
    d = stalled(0.5, 0.4, 0.3)
    assert d["periods"] + d["missed"] == 500, d
    assert d["missed"] >= 1 and sum(d["missed_by_stretch"].values()) == d["missed"], d
