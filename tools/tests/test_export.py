import csv
import io
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import PREFIX, RUN, entry_point, synthetic_records, write_log, write_truth_log
from dat_tools import export


def end_event(dat, step, reason="ok"):
    """The plant's EVENT end of run RUN at step."""
    ev = dat.event_t()
    ev.run, ev.step, ev.kind, ev.reason = RUN, step, "end", reason
    return ev


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_header_order_and_values(tmp_path, dat, capsys):
    steps = [0, 10, 20, 30, 35]  # final step 35 comes early: not a gap
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records(steps, n=3, p=2))
    out = tmp_path / "t.csv"
    assert export.main([str(log), "-o", str(out)]) == 0
    rows = read_csv(out)
    expect = ["t"]
    for i in range(3):
        for f in ("x", "v", "r", "vr"):
            expect += [f"{f}{i}_0", f"{f}{i}_1"]
    assert rows[0] == expect
    assert len(rows) == 1 + len(steps)
    assert [float(r[0]) for r in rows[1:]] == [s * 1e-3 for s in steps]
    row = dict(zip(rows[0], rows[3]))  # step 20
    assert float(row["x2_1"]) == 20 + 20 + 0.1
    assert float(row["v1_0"]) == -(20 + 10)
    assert float(row["r0_1"]) == 2 * (20 + 0.1)
    assert float(row["vr2_0"]) == (20 + 20) / 3
    assert row["vr2_0"] == repr((20 + 20) / 3)  # repr: exact round trip
    assert "wrote 5 TRUTH rows" in capsys.readouterr().err


def test_sorted_by_step_and_deterministic(tmp_path, dat):
    recs = synthetic_records([0, 10, 20, 30], n=2, p=1)
    # write in scrambled log order: rows must still come out in step order
    items = []
    from conftest import truth_msg
    for j, rec in enumerate(reversed(recs)):
        items.append((1000 + j, PREFIX + "TRUTH", truth_msg(dat, rec)))
    log = write_log(tmp_path / "log.lcm", items)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert export.main([str(log), "-o", str(a)]) == 0
    log2 = write_log(tmp_path / "log2.lcm", items)
    assert export.main([str(log2), "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    rows = read_csv(a)
    assert rows[0] == ["t", "x0_0", "v0_0", "r0_0", "vr0_0", "x1_0", "v1_0", "r1_0", "vr1_0"]
    assert [float(r[1]) for r in rows[1:]] == [0.0, 10.0, 20.0, 30.0]


def test_dim3_and_stdout(tmp_path, dat, capsys, monkeypatch):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 1, 2], n=1, p=3))
    assert export.main([str(log)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split(",") == ["t"] + [f"{f}0_{k}" for f in ("x", "v", "r", "vr") for k in range(3)]
    assert len(lines) == 4
    # -o - is stdout too (it wrote a file named '-' into the current directory)
    monkeypatch.chdir(tmp_path)
    assert export.main([str(log), "-o", "-"]) == 0
    assert capsys.readouterr().out.splitlines() == lines and not (tmp_path / "-").exists()


def test_missing_steps_fail(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 40, 50, 60]))
    assert export.main([str(log), "-o", str(tmp_path / "x.csv")]) == 1
    err = capsys.readouterr().err
    assert "missing TRUTH steps" in err and "20->40" in err
    assert not (tmp_path / "x.csv").exists()


def test_missing_start_fails(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([30, 40, 50, 60]))
    assert export.main([str(log)]) == 1
    assert "about 3 message(s) lost: start->30" in capsys.readouterr().err  # 0, 10, 20


def test_a_lost_truth_0_is_missing_and_counted(tmp_path, dat, capsys):
    """TRUTH(0) is the initial state (the plots' squares): its loss alone fails
    the export (it passed while the first step was within one stride), and with
    TRUTH(10) lost too the count is 2, not 1."""
    log = write_truth_log(tmp_path / "a.lcm", dat, synthetic_records([10, 20, 30, 40]))
    assert export.main([str(log)]) == 1
    assert "about 1 message(s) lost: start->10" in capsys.readouterr().err
    log = write_truth_log(tmp_path / "b.lcm", dat, synthetic_records([20, 30, 40, 50]))
    assert export.main([str(log)]) == 1
    assert "about 2 message(s) lost: start->20" in capsys.readouterr().err


def test_a_lost_final_truth_is_missing(tmp_path, dat, capsys):
    """The plant publishes TRUTH at the end step (the final state): with EVENT end
    at 40, a log whose last TRUTH is 30 misses it (it passed: within one stride)."""
    ev = end_event(dat, 40)
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30]),
                          extra=[(1_800_000_000_000_000, PREFIX + "EVENT", ev)])
    assert export.main([str(log)]) == 1
    assert "last TRUTH step 30, run ended at step 40" in capsys.readouterr().err
    log = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records([0, 10, 20, 30, 40]),
                          extra=[(1_800_000_000_000_000, PREFIX + "EVENT", ev)])
    assert export.main([str(log), "-o", str(tmp_path / "w.csv")]) == 0


def test_stride_from_summary_json_catches_every_other_truth_lost(tmp_path, dat, capsys):
    """Every other TRUTH lost looks like a stride of 20; the run's summary.json
    next to the log says 10 (dat-sil's truth_every, dat-batch's truth_every_logged)."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 20, 40, 60]))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0  # no summary: inferred 20
    (tmp_path / "summary.json").write_text('{"status": "ok", "truth_every": 10}')
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    assert "larger than the stride 10 (truth_every from summary.json), about 3 message(s) lost" \
        in capsys.readouterr().err
    (tmp_path / "summary.json").write_text('{"truth_every_logged": 20, "truth_every": 10}')  # dat-batch's wins
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0
    (tmp_path / "summary.json").write_text('not json')
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0  # ignored: inferred


def test_stride_of_a_summary_of_another_run_is_not_used(tmp_path, dat, capsys):
    """summary.json's run ties it to its log: the stride of a summary of
    another run (copied next to this log) is named in a warning and not used;
    that of the log's own run is."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 20, 40, 60]))
    (tmp_path / "summary.json").write_text(f'{{"run": {RUN + 1}, "truth_every": 10}}')
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0  # inferred 20: whole
    err = capsys.readouterr().err
    assert f"truth_every from summary.json is of run {RUN + 1}, the log's TRUTH of run {RUN}" in err, err
    (tmp_path / "summary.json").write_text(f'{{"run": {RUN}, "truth_every": 10}}')
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    err = capsys.readouterr().err
    assert "larger than the stride 10 (truth_every from summary.json)" in err and "another run" not in err, err


def test_foreign_truth_channel_and_bad_event_are_skipped(tmp_path, dat, capsys):
    """A log of a shared bus: another system's GPS_TRUTH (not a dat.truth_t) is
    skipped with a note (it failed the export); an EVENT that does not decode is
    skipped with a warning (it was a traceback)."""
    ev = end_event(dat, 20)
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]),
                          extra=[(1_800_000_000_000_000, "GPS_TRUTH", b"\x01" * 40),
                                 (1_800_000_000_000_001, PREFIX + "EVENT", ev.encode()[:12])])
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0
    err = capsys.readouterr().err
    assert "channel GPS_TRUTH: its messages are not dat.truth_t (fingerprint 0101010101010101); skipped" in err
    assert f"channel {PREFIX}EVENT: an undecodable dat.event_t" in err
    assert len(read_csv(tmp_path / "a.csv")) == 4


def test_lost_count_rounds_up_for_a_gap_off_the_stride(tmp_path, dat, capsys):
    """Steps 0, 10, 20, 45 at stride 10: 30 and 40 are missing, so 'about 2' (a
    floor of 25 / 10 would say 1)."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 45]))
    assert export.main([str(log), "--truth-every", "10"]) == 1
    assert "about 2 message(s) lost: 20->45" in capsys.readouterr().err


def test_explicit_truth_every(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 20, 40, 60]))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0
    assert export.main([str(log), "--truth-every", "10"]) == 1
    assert "stride 10" in capsys.readouterr().err


def test_utime_needs_channel(tmp_path, dat, capsys):
    """--utime adds a column to a --channel export only; on the TRUTH CSV it is refused, not ignored."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    with pytest.raises(SystemExit) as e:
        export.main([str(log), "--utime", "-o", str(tmp_path / "a.csv")])
    assert e.value.code == 2
    assert "--utime needs --channel" in capsys.readouterr().err
    assert not (tmp_path / "a.csv").exists()
    assert export.main([str(log), "--channel", PREFIX + "TRUTH", "--utime", "-o", str(tmp_path / "b.csv")]) == 0
    assert read_csv(tmp_path / "b.csv")[0][0] == "utime"


def test_truth_only_options_with_channel_are_refused(tmp_path, dat, capsys):
    """--truth-every and --allow-gaps are about the TRUTH export; with --channel they were
    ignored without a word (the channel's CSV written, exit 0). Now a usage error, exit 2,
    naming the option, and no CSV is made."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    out = tmp_path / "a.csv"
    for opt in (["--truth-every", "10"], ["--allow-gaps"]):
        with pytest.raises(SystemExit) as e:
            export.main([str(log), "--channel", PREFIX + "TRUTH", *opt, "-o", str(out)])
        assert e.value.code == 2, opt
        assert (f"dat-export: error: {opt[0]} applies only to the TRUTH export, not with --channel"
                in capsys.readouterr().err), opt
        assert not out.exists()


def test_missing_end_fails(tmp_path, dat, capsys):
    ev = end_event(dat, 100, "")
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30]),
                          extra=[(1_800_000_000_000_000, PREFIX + "EVENT", ev)])
    assert export.main([str(log)]) == 1
    assert "run ended at step 100" in capsys.readouterr().err


def test_two_runs_fail(tmp_path, dat, capsys):
    from conftest import truth_msg
    recs = synthetic_records([0, 10, 20])
    items = [(k, PREFIX + "TRUTH", truth_msg(dat, r, run=RUN)) for k, r in enumerate(recs)]
    items += [(10 + k, PREFIX + "TRUTH", truth_msg(dat, r, run=RUN + 1)) for k, r in enumerate(recs)]
    log = write_log(tmp_path / "log.lcm", items)
    assert export.main([str(log)]) == 1
    err = capsys.readouterr().err
    assert "2 different runs" in err and str(RUN + 1) in err


def test_duplicate_steps_fail(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 10, 20]))
    assert export.main([str(log)]) == 1
    assert "duplicate TRUTH steps" in capsys.readouterr().err


def test_no_truth_fails(tmp_path, dat, capsys):
    c = dat.command_t()
    log = write_log(tmp_path / "log.lcm", [(1, PREFIX + "COMMAND_0", c)])
    assert export.main([str(log)]) == 1
    assert "no TRUTH messages" in capsys.readouterr().err


def test_missing_log_fails(tmp_path, capsys):
    assert export.main([str(tmp_path / "nope.lcm")]) == 1
    assert "no such log file" in capsys.readouterr().err


def test_channel_export(tmp_path, dat):
    items = []
    for k in range(3):
        s = dat.sensor_t()
        s.run, s.step, s.t, s.agent, s.dim = RUN, k, k * 1e-3, 1, 2
        s.num_neighbors = 2
        s.neighbor = [0, 2]
        s.rel_pos = [[0.5 * k, -1.0, 0.0], [1.5, 2.5, 0.0]]
        s.pos, s.vel, s.r, s.vr, s.ar = [1.0, 2.0, 0.0], [3.0, 4.0, 0.0], [0.0] * 3, [0.0] * 3, [0.1 * k, 0, 0]
        items.append((100 + k, PREFIX + "SENSOR_1", s))
    items.append((50, PREFIX + "SENSOR_0", dat.sensor_t()))
    log = write_log(tmp_path / "log.lcm", items)
    out = tmp_path / "s.csv"
    assert export.main([str(log), "--channel", PREFIX + "SENSOR_1", "-o", str(out), "--utime"]) == 0
    rows = read_csv(out)
    h = rows[0]
    assert h[:8] == ["utime", "run", "step", "t", "agent", "dim", "num_neighbors", "neighbor_0"]
    assert "rel_pos_1_1" in h and "ar_2" in h
    assert len(rows) == 4
    r2 = dict(zip(h, rows[3]))
    assert r2["utime"] == "102" and r2["step"] == "2" and float(r2["rel_pos_0_0"]) == 1.0
    assert float(r2["ar_0"]) == 0.1 * 2 and r2["neighbor_1"] == "2"


def test_channel_unknown(tmp_path, dat, capsys):
    log = write_log(tmp_path / "log.lcm", [(1, "X", b"\x01" * 16), (2, PREFIX + "HELLO", dat.hello_t())])
    assert export.main([str(log), "--channel", "X"]) == 1
    assert "unknown fingerprint" in capsys.readouterr().err
    assert export.main([str(log), "--channel", "Y"]) == 1
    assert "no messages on channel Y" in capsys.readouterr().err


def test_console_script(tmp_path, dat):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    r = subprocess.run([entry_point("dat-export"), str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("t,x0_0,x0_1,v0_0")
    r = subprocess.run([entry_point("dat-export"), str(tmp_path / "none.lcm")], capture_output=True, text=True)
    assert r.returncode == 1 and "error" in r.stderr


def test_allow_gaps_warns_and_writes(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 40, 50, 60]))
    out = tmp_path / "x.csv"
    assert export.main([str(log), "-o", str(out), "--allow-gaps"]) == 0
    err = capsys.readouterr().err
    assert f"warning: {log}: missing TRUTH steps" in err and "about 1 message(s) lost" in err
    assert len(read_csv(out)) == 1 + 6


def test_decode_truth_equals_lcm_gen_decode(dat):
    """The numpy view of a TRUTH message holds the values dat.truth_t.decode gives
    (the layout of lcm_types/dat_truth_t.lcm), at n = 1 and 7 and for p < 3; a
    length that does not fit falls back to lcm-gen's decoder, which raises."""
    import numpy as np
    import pytest
    from conftest import truth_msg
    for n, p in ((1, 1), (7, 2), (3, 3)):
        rec = synthetic_records([40], n=n, p=p)[0]
        rec["u"] = np.arange(n * p, dtype=float).reshape(n, p) * 1e-300  # subnormal-ish, signs
        rec["w"] = -rec["x"] / 7
        data = truth_msg(dat, rec).encode()
        ref = dat.truth_t.decode(data)
        got = export.decode_truth(dat, data)
        assert (got.run, got.step, got.t, got.n, got.dim) == (ref.run, ref.step, ref.t, ref.n, ref.dim)
        for f in ("x", "v", "r", "vr", "u", "w"):
            assert getattr(got, f).tolist() == [list(row) for row in getattr(ref, f)], f
    with pytest.raises(Exception):
        export.decode_truth(dat, data[:-5])


def test_output_that_is_not_a_regular_file_is_written_as_given(tmp_path, dat):
    """-o onto a symlink writes the link's target, onto a character device (a
    copy of /dev/null's node, made here) or a FIFO writes into it: only a
    regular or new file goes through a temporary file and a rename (which
    replaced /dev/null with the CSV when the test suite exported to it as root)."""
    import stat
    import threading
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    assert export.main([str(log), "-o", str(tmp_path / "plain.csv")]) == 0
    want = (tmp_path / "plain.csv").read_bytes()
    assert len(want) > 100 and not list(tmp_path.glob(".dat-export-*"))
    (tmp_path / "target.csv").write_text("old")
    (tmp_path / "link.csv").symlink_to(tmp_path / "target.csv")
    assert export.main([str(log), "-o", str(tmp_path / "link.csv")]) == 0
    assert (tmp_path / "link.csv").is_symlink() and (tmp_path / "target.csv").read_bytes() == want
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    assert export.main([str(log), "-o", str(fifo)]) == 0
    reader.join(10)
    assert got == [want] and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    (tmp_path / "ro.csv").write_text("x")
    os.chmod(tmp_path / "ro.csv", 0o640)
    assert export.main([str(log), "-o", str(tmp_path / "ro.csv")]) == 0
    assert stat.S_IMODE(os.stat(tmp_path / "ro.csv").st_mode) == 0o640  # its mode kept
    assert (tmp_path / "ro.csv").read_bytes() == want


def test_output_onto_a_device_node_is_written_into_it(tmp_path, dat):
    """-o onto a character device (a copy of /dev/null's node, made here; root
    only) writes into it, and does not replace it by the CSV."""
    import stat
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    try:
        os.mknod(tmp_path / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("not root: no device node to try")
    assert export.main([str(log), "-o", str(tmp_path / "null")]) == 0
    assert stat.S_ISCHR(os.lstat(tmp_path / "null").st_mode), "the device node was replaced"


def test_a_failed_export_leaves_the_old_file_through_a_symlink_too(tmp_path, dat):
    """The export fails (no TRUTH): a regular file and a symlink's target keep
    their contents, no temporary file is left; a new file gets the umask's mode."""
    import stat
    empty = write_log(tmp_path / "empty.lcm", [(1, PREFIX + "EVENT", b"\x00" * 12)])
    (tmp_path / "target.csv").write_text("precious")
    (tmp_path / "link.csv").symlink_to(tmp_path / "target.csv")
    (tmp_path / "plain.csv").write_text("precious")
    for out in ("link.csv", "plain.csv"):
        assert export.main([str(empty), "-o", str(tmp_path / out)]) == 1
    assert (tmp_path / "target.csv").read_text() == "precious" == (tmp_path / "plain.csv").read_text()
    assert (tmp_path / "link.csv").is_symlink() and not list(tmp_path.glob(".dat-export-*"))
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10]))
    old = os.umask(0o027)
    try:
        assert export.main([str(log), "-o", str(tmp_path / "new.csv")]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "new.csv").st_mode) == 0o640


def test_output_that_is_the_log_is_refused(tmp_path, dat, capsys):
    """-o LOG (or a link to it, or a hard link, with --channel too) replaced
    the log by the CSV, exit 0: refused, the log kept."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    data = log.read_bytes()
    (tmp_path / "link.lcm").symlink_to(log)
    os.link(log, tmp_path / "hard.lcm")
    for out, extra in ((log, []), (log, ["--channel", PREFIX + "TRUTH"]), (tmp_path / "link.lcm", []),
                       (tmp_path / "hard.lcm", []), (log, ["--allow-gaps"])):
        assert export.main([str(log), "-o", str(out)] + extra) == 1, (out, extra)
        err = capsys.readouterr().err
        assert f"dat-export: error: {out}: the output is the input log {log}" in err, err
        assert log.read_bytes() == data
    assert export.main([str(tmp_path), "-o", str(log)]) == 1  # the run directory's log.lcm
    assert "the output is the input log" in capsys.readouterr().err and log.read_bytes() == data
    assert export.main([str(log), "-o", str(tmp_path / "t.csv")]) == 0  # another file: written


def summary_of(status="ok", steps_done=40, run=RUN, **more):
    return json.dumps(dict({"run": run, "status": status, "steps_done": steps_done}, **more))


def test_a_cut_off_log_of_a_completed_run_misses_its_end(tmp_path, dat, capsys):
    """A log cut off after the run completed has lost its EVENT end: the
    summary of its run (status ok, steps_done 40) says where the last TRUTH
    must be; it exported short, exit 0.  Not held to a summary of another run
    or of a run that stopped early."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30]))
    (tmp_path / "summary.json").write_text(summary_of())
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    err = capsys.readouterr().err
    assert (f"dat-export: error: {log}: missing TRUTH steps at the end: last TRUTH step 30, run ended at step 40 "
            "(steps_done of summary.json, status ok; the plant publishes") in err, err
    assert not (tmp_path / "a.csv").exists()
    assert export.main([str(log), "--allow-gaps", "-o", str(tmp_path / "a.csv")]) == 0
    assert "warning:" in capsys.readouterr().err and len(read_csv(tmp_path / "a.csv")) == 5
    for other in (summary_of(run=RUN + 1), summary_of(status="agent error"), summary_of(steps_done=None)):
        (tmp_path / "summary.json").write_text(other)
        assert export.main([str(log), "-o", str(tmp_path / "b.csv")]) == 0, other
    (tmp_path / "summary.json").write_text(summary_of(steps_done=30))
    assert export.main([str(log), "-o", str(tmp_path / "c.csv")]) == 0
    assert (tmp_path / "c.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_truth_after_the_runs_end_is_not_called_missing(tmp_path, dat, capsys):
    """A last TRUTH past the step the run ended at (summary steps_done 20, TRUTH to 30) is an
    error too (the log and the summary disagree), but nothing is missing: it was reported as
    'missing TRUTH steps at the end'."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30]))
    (tmp_path / "summary.json").write_text(summary_of(steps_done=20))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    err = capsys.readouterr().err
    assert (f"dat-export: error: {log}: TRUTH steps after the end: last TRUTH step 30, run ended at step 20 "
            "(steps_done of summary.json, status ok; the plant publishes nothing after its final state)") in err, err
    assert "missing" not in err, err
    assert not (tmp_path / "a.csv").exists()


def test_errors_name_the_log(tmp_path, dat, capsys):
    """Every error about the log's content names the file."""
    c = dat.command_t()
    cases = [
        (write_log(tmp_path / "none.lcm", [(1, PREFIX + "COMMAND_0", c)]), [], "no TRUTH messages in the log"),
        (write_truth_log(tmp_path / "dup.lcm", dat, synthetic_records([0, 10, 10, 20])), [],
         "duplicate TRUTH steps"),
        (write_truth_log(tmp_path / "gap.lcm", dat, synthetic_records([0, 10, 20, 40, 50])), [],
         "missing TRUTH steps: 1 gap(s)"),
        (write_truth_log(tmp_path / "n0.lcm", dat, [dict(synthetic_records([0])[0], x=np.zeros((0, 2)))]), [],
         "TRUTH step 0: bad n=0"),
        (write_log(tmp_path / "junk.lcm", [(1, "X", b"\x01" * 16)]), ["--channel", "X"],
         "channel X: message 0 (log event 0 at byte 0) has unknown fingerprint"),
    ]
    for log, extra, what in cases:
        assert export.main([str(log)] + extra) == 1, log
        err = capsys.readouterr().err
        assert f"dat-export: error: {log}: {what}" in err, err


def test_a_run_directory_and_an_empty_log(tmp_path, dat, capsys):
    """dat-export RUN_DIR exports RUN_DIR/log.lcm, as dat-plot takes it (it said
    'no such log file'); a 0-byte log says it is empty; a directory without a
    log says so."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0
    assert export.main([str(tmp_path), "-o", str(tmp_path / "b.csv")]) == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "log.lcm").write_bytes(b"")
    for extra in ([], ["--channel", PREFIX + "TRUTH"]):
        assert export.main([str(tmp_path / "empty" / "log.lcm")] + extra) == 1
        assert f"{tmp_path / 'empty' / 'log.lcm'}: empty file (0 bytes)" in capsys.readouterr().err
    (tmp_path / "nolog").mkdir()
    assert export.main([str(tmp_path / "nolog")]) == 1
    assert f"{tmp_path / 'nolog' / 'log.lcm'}: no such log file (the directory {tmp_path / 'nolog'} has no log.lcm)" \
        in capsys.readouterr().err


def _run_limited(args, tmp_path, limit=0):
    """A tool as a process, stdout to a file under a file size limit (writes
    fail with EFBIG, as on a full disk with ENOSPC)."""
    import resource
    import sys

    with open(tmp_path / "stdout.txt", "wb") as out:
        return subprocess.run([sys.executable, "-B", "-m"] + args, stdout=out, stderr=subprocess.PIPE, text=True,
                              preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))


def test_stdout_errors(tmp_path, dat):
    """stdout that cannot be written: one line, exit 1; a closed pipe
    (`dat-export LOG | head -c 10`): exit 0 quietly (it was 'error: cannot
    write stdout: Broken pipe', exit 1), as dat-inspect does."""
    import sys

    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records(range(0, 20000, 10)))
    r = _run_limited(["dat_tools.export", str(log)], tmp_path)
    assert r.returncode == 1 and r.stderr == "dat-export: error: cannot write stdout: [Errno 27] File too large\n", \
        r.stderr
    for prog in ("dat_tools.export", "dat_tools.inspect"):
        p = subprocess.Popen([sys.executable, "-B", "-m", prog, str(log)] + (["--decode", PREFIX + "TRUTH"]
                             if prog.endswith("inspect") else []), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        assert len(p.stdout.read(10)) == 10
        p.stdout.close()
        err = p.stderr.read().decode()
        assert p.wait() == 0 and err == "", (prog, err)


def test_output_file_beyond_the_size_limit_is_one_line_and_no_temp_file(tmp_path, dat):
    """-o onto a file whose write fails (a file size limit; ENOSPC takes the
    same path): one line naming it, exit 1, the temporary file removed (the
    close after the failed write failed again, with a chained traceback, and
    left the .tmp behind)."""
    import resource
    import sys

    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records(range(0, 20000, 10)))
    (tmp_path / "o").mkdir()
    for extra in ([], ["--channel", PREFIX + "TRUTH"]):
        r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.export", str(log), "-o", str(tmp_path / "o" / "y.csv")]
                           + extra, capture_output=True, text=True,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (20480, 20480)))
        assert r.returncode == 1, r.stderr
        assert r.stderr == f"dat-export: error: cannot write {tmp_path / 'o' / 'y.csv'}: [Errno 27] File too large\n", \
            r.stderr
        assert list((tmp_path / "o").iterdir()) == [], list((tmp_path / "o").iterdir())


def test_an_output_that_cannot_be_opened_is_one_line_naming_it(tmp_path, dat):
    """-o in a directory that does not exist, -o an existing directory, -o
    under a regular file (with and without --channel): one line naming the -o
    given (not the temporary file beside it), exit 1, nothing created. It was
    that line and then three chained tracebacks ending in 'I/O operation on
    closed file': the failed open left stdout as the output, which was closed."""
    import sys

    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20]))
    (tmp_path / "adir").mkdir()
    before = sorted(tmp_path.rglob("*"))
    cases = [(tmp_path / "no" / "dir" / "x.csv", f"[Errno 2] No such file or directory (no directory {tmp_path / 'no' / 'dir'})"),
             (tmp_path / "adir", "[Errno 21] Is a directory"),
             (tmp_path / "log.lcm" / "x.csv", "[Errno 20] Not a directory")]
    for out, why in cases:
        for extra in ([], ["--channel", PREFIX + "TRUTH"]):
            r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.export", str(log), "-o", str(out)] + extra,
                               capture_output=True, text=True)
            assert (r.returncode, r.stderr, r.stdout) == (1, f"dat-export: error: cannot write {out}: {why}\n", ""), \
                (out, extra, r.stderr)
            assert sorted(tmp_path.rglob("*")) == before, (out, extra)


def test_an_undecodable_channel_message_is_named_and_salvage_exports_the_rest(tmp_path, dat, capsys):
    """--channel: one message with a flipped fingerprint byte stopped the
    export ('message 15 has unknown fingerprint', no position; --salvage did
    not help). Now the error names its log event, byte and the step before it;
    --salvage skips it (one warning line) and exports the other rows."""
    from conftest import flip_fingerprint, patch_message

    items = []
    for k in range(30):
        c = dat.command_t()
        c.run, c.step, c.agent, c.dim = RUN, k, 0, 2
        items.append((1000 + k, PREFIX + "COMMAND_0", c))
    log = write_log(tmp_path / "log.lcm", items)
    ev = patch_message(log, PREFIX + "COMMAND_0", 15, flip_fingerprint)
    pos = f"message 15 (log event {ev.num} at byte {ev.byte}, after step 14) has unknown fingerprint"
    out = tmp_path / "c.csv"
    assert export.main([str(log), "--channel", PREFIX + "COMMAND_0", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"dat-export: error: {log}: channel {PREFIX}COMMAND_0: {pos} ") and \
        err.endswith("(--salvage skips undecodable messages and exports the rest)\n"), err
    assert not out.exists()
    assert export.main([str(log), "--channel", PREFIX + "COMMAND_0", "-o", str(out), "--salvage"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"dat-export: warning: {log}: channel {PREFIX}COMMAND_0: skipped 1 undecodable "
                             f"message(s) of 30: {pos} ") and len(err) == 2, err
    rows = read_csv(out)
    assert [int(r[rows[0].index("step")]) for r in rows[1:]] == [k for k in range(30) if k != 15]


def test_an_undecodable_truth_is_named_and_skipped_only_with_salvage_and_allow_gaps(tmp_path, dat, capsys):
    """A TRUTH whose n is 100000 (its data too short for that) failed with
    'undecodable dat.truth_t: unpack requires a buffer of 24 bytes', naming
    no message. Now its index, log event, byte and the step before it; the
    CSV would lack its row, so --salvage alone still refuses and --salvage
    --allow-gaps writes the rest (warnings: the skip, and the gap). A TRUTH
    with a flipped fingerprint byte among dat.truth_t messages is corrupt too
    (it was taken for another system's channel, then a 'missing TRUTH steps')."""
    from conftest import flip_fingerprint, patch_message, set_truth_n

    recs = synthetic_records(range(0, 60, 10))
    for patch, why in ((set_truth_n, "does not decode as dat.truth_t (465 bytes: truncated or corrupt: "),
                       (flip_fingerprint, "has fingerprint ")):
        log = write_truth_log(tmp_path / "log.lcm", dat, recs)
        ev = patch_message(log, PREFIX + "TRUTH", 2, patch)
        pos = f"channel {PREFIX}TRUTH: TRUTH message 2 (log event {ev.num} at byte {ev.byte}, after step 10) {why}"
        out = tmp_path / "t.csv"
        for extra in ([], ["--salvage"], ["--allow-gaps"]):
            assert export.main([str(log), "-o", str(out)] + extra) == 1, (why, extra)
            err = capsys.readouterr().err
            assert err.startswith(f"dat-export: error: {log}: {pos}") and err.count("\n") == 1, (extra, err)
            assert "--allow-gaps" in err and not out.exists()
        assert export.main([str(log), "-o", str(out), "--salvage", "--allow-gaps"]) == 0
        err = capsys.readouterr().err.splitlines()
        assert err[0].startswith(f"dat-export: warning: {log}: {pos.replace('TRUTH message 2', 'skipped 1 undecodable TRUTH message(s) of 6: TRUTH message 2')}"), err
        assert "missing TRUTH steps: 1 gap(s)" in err[1] and "10->30" in err[1], err
        assert [r[0] for r in read_csv(out)[1:]] == ["0.0", "0.01", "0.03", "0.04", "0.05"]
        out.unlink()

# ---------------------------------------------------------------- from a hand mutation audit
def test_a_truth_dim_outside_1_to_3_is_refused(tmp_path, dat, capsys):
    """dat.truth_t's arrays have 3 components: a (corrupt) dim of 4 would give a header with x0_3
    and rows one cell short per field; dim 0 no columns. Both are an error naming the step."""
    from conftest import truth_msg
    for dim in (4, 0, -1):
        items = []
        for j, rec in enumerate(synthetic_records([0, 10, 20], n=3, p=2)):
            m = truth_msg(dat, rec)
            m.dim = dim
            items.append((1000 + j, PREFIX + "TRUTH", m))
        log = write_log(tmp_path / f"dim{dim}.lcm", items)
        assert export.main([str(log), "-o", str(tmp_path / "x.csv")]) == 1, dim
        assert f"dat-export: error: {log}: TRUTH step 0: bad n=3 or dim={dim}" in capsys.readouterr().err
        assert not (tmp_path / "x.csv").exists()


def test_a_lost_start_off_the_stride_counts_every_lost_truth(tmp_path, dat, capsys):
    """First TRUTH at 15 with stride 10: TRUTH 0 and 10 are lost (2, rounded up), not 1."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([15, 25, 35, 45]))
    assert export.main([str(log), "--truth-every", "10"]) == 1
    assert "about 2 message(s) lost: start->15" in capsys.readouterr().err


def test_duplicate_step_0_fails(tmp_path, dat, capsys):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 0, 10, 20]))
    assert export.main([str(log), "-o", str(tmp_path / "x.csv")]) == 1
    assert "duplicate TRUTH steps: [0]" in capsys.readouterr().err


def test_summary_with_truth_every_1_and_run_0_is_used(tmp_path, dat, capsys):
    """summary.json's truth_every 1 (a TRUTH every step) is a stride, and run 0 (dat-batch --run 0)
    a run: every other TRUTH lost is caught, and a cut-off log of run 0 is held to steps_done."""
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 2, 4, 6]), run=0)
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0  # no summary: inferred 2
    (tmp_path / "summary.json").write_text(summary_of(run=0, steps_done=6, truth_every=1))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    assert "larger than the stride 1 (truth_every from summary.json), about 3 message(s) lost" \
        in capsys.readouterr().err
    (tmp_path / "summary.json").write_text(summary_of(run=0, steps_done=8, truth_every=2))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    assert "last TRUTH step 6, run ended at step 8 (steps_done of summary.json" in capsys.readouterr().err


def test_an_abort_event_is_not_the_end_of_the_run(tmp_path, dat, capsys):
    """Only EVENT "end" says where the final TRUTH is: the launcher's "abort" (step -1) or the
    plant's (at the step it stopped) and "start" (step 0) do not."""
    for kind, step in (("abort", -1), ("abort", 25), ("start", 0)):
        ev = end_event(dat, step, "join timeout")
        ev.kind = kind
        log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10, 20, 30]),
                              extra=[(1_800_000_000_000_000, PREFIX + "EVENT", ev)])
        assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 0, (kind, step, capsys.readouterr().err)
        assert len(read_csv(tmp_path / "a.csv")) == 5


def test_channel_export_of_a_shorter_array_leaves_its_cells_empty(tmp_path, dat):
    """--channel's columns are the union over the messages: a HELLO with 1 neighbour after one with
    3 has empty neighbor_1, neighbor_2 cells (not 0, which is agent 0)."""
    items = []
    for k, nb in enumerate(([1, 2, 3], [0])):
        h = dat.hello_t()
        h.run, h.agent, h.algorithm, h.dim, h.num_neighbors, h.neighbor, h.arith = RUN, k, 1, 2, len(nb), nb, "double"
        items.append((100 + k, PREFIX + "HELLO", h))
    log = write_log(tmp_path / "log.lcm", items)
    assert export.main([str(log), "--channel", PREFIX + "HELLO", "-o", str(tmp_path / "h.csv")]) == 0
    rows = [dict(zip(read_csv(tmp_path / "h.csv")[0], r)) for r in read_csv(tmp_path / "h.csv")[1:]]
    assert [r["neighbor_0"] for r in rows] == ["1", "0"]
    assert [(r["neighbor_1"], r["neighbor_2"]) for r in rows] == [("2", "3"), ("", "")]


def test_channel_export_of_mixed_types_fails(tmp_path, dat, capsys):
    """A channel with two types (a HELLO among SENSORs) would mix their columns in one CSV: an error
    naming both and where."""
    s = dat.sensor_t()
    s.run, s.agent, s.dim = RUN, 1, 2
    log = write_log(tmp_path / "log.lcm", [(1, "MIX", s), (2, "MIX", s), (3, "MIX", dat.hello_t())])
    assert export.main([str(log), "--channel", "MIX", "-o", str(tmp_path / "m.csv")]) == 1
    assert (f"dat-export: error: {log}: channel MIX: mixed types dat.sensor_t and dat.hello_t (log event 2 at byte "
            in capsys.readouterr().err)
    assert not (tmp_path / "m.csv").exists()


def test_truth_of_two_prefixes_or_with_a_dim_that_changes_fails(tmp_path, dat, capsys):
    """TRUTH on two channels (two prefixes, one run id: steps that do not even repeat) is two runs;
    a TRUTH whose dim differs from the first's would not fit the header. Both are errors."""
    from conftest import truth_msg
    recs = synthetic_records([0, 10, 20, 30], n=2, p=2)
    items = [(k, ("A_" if k < 2 else "B_") + "TRUTH", truth_msg(dat, r)) for k, r in enumerate(recs)]
    log = write_log(tmp_path / "two.lcm", items)
    assert export.main([str(log)]) == 1
    assert "the log holds TRUTH on several channels (A_TRUTH, B_TRUTH)" in capsys.readouterr().err
    items = [(k, PREFIX + "TRUTH", truth_msg(dat, r, dim=3 if k == 2 else None)) for k, r in enumerate(recs)]
    log = write_log(tmp_path / "dim.lcm", items)
    assert export.main([str(log), "-o", str(tmp_path / "d.csv")]) == 1
    assert "TRUTH step 20: n=2 dim=3 differ from n=2 dim=2 before" in capsys.readouterr().err


def test_a_single_truth_not_at_step_0_is_a_missing_start(tmp_path, dat, capsys):
    """The first TRUTH must be at step 0 also when the log has just one (no stride to infer, none
    given): a lone TRUTH at step 30 is TRUTH(0) lost (it exported as the run, exit 0); at step 0
    it is the run's one TRUTH. With the stride known the count is given as for more TRUTH."""
    log = write_truth_log(tmp_path / "one.lcm", dat, synthetic_records([30]))
    assert export.main([str(log), "-o", str(tmp_path / "a.csv")]) == 1
    err = capsys.readouterr().err
    assert (f"dat-export: error: {log}: missing TRUTH steps: the only TRUTH is at step 30, not 0 (the plant "
            "publishes the initial state at step 0; no stride to count the lost ones by): start->30") in err, err
    assert not (tmp_path / "a.csv").exists()
    assert export.main([str(log), "--allow-gaps", "-o", str(tmp_path / "a.csv")]) == 0
    assert "warning:" in capsys.readouterr().err and len(read_csv(tmp_path / "a.csv")) == 2
    assert export.main([str(log), "--truth-every", "10"]) == 1
    assert "larger than the stride 10 (truth_every), about 3 message(s) lost: start->30" in capsys.readouterr().err
    log = write_truth_log(tmp_path / "zero.lcm", dat, synthetic_records([0]))
    assert export.main([str(log), "-o", str(tmp_path / "z.csv")]) == 0
