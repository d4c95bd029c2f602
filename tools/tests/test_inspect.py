import json
import math
import os
import subprocess

import pytest

from conftest import PREFIX, RUN, entry_point, synthetic_records, truth_msg, write_log
from dat_tools import inspect as di


def make_log(tmp_path, dat):
    """100 Hz COMMAND_0 with steps 0..19 minus 7 and 8; TRUTH every 10 steps
    with one missing (30); a HELLO; an EVENT; one unknown message."""
    t0 = 1_700_000_000_000_000
    items = []
    for k in range(20):
        if k in (7, 8):
            continue
        c = dat.command_t()
        c.run, c.step, c.agent, c.dim = RUN, k, 0, 2
        c.u, c.w = [0.1 * k, 0.0, 0.0], [1.0, float("nan"), 0.0]
        items.append((t0 + 10_000 * k, PREFIX + "COMMAND_0", c))
    for rec in synthetic_records([0, 10, 20, 40, 50, 55], n=2, p=2):
        items.append((t0 + 1000 * rec["step"] + 1, PREFIX + "TRUTH", truth_msg(dat, rec)))
    h = dat.hello_t()
    h.run, h.agent, h.algorithm, h.dim, h.num_neighbors, h.neighbor, h.arith = RUN, 0, 1, 2, 2, [1, 9], "double"
    items.append((t0 + 5, PREFIX + "HELLO", h))
    e = dat.event_t()
    e.run, e.step, e.kind, e.reason = RUN, 0, "start", ""
    items.append((t0 + 2, PREFIX + "EVENT", e))
    items.append((t0 + 300_000, "JUNK", b"\xde\xad\xbe\xef" * 4))
    items.sort(key=lambda it: it[0])
    return write_log(tmp_path / "log.lcm", items)


def table_rows(out):
    lines = out.splitlines()
    hdr = lines[1].split()
    return {l.split()[0]: dict(zip(hdr, l.split())) for l in lines[2:]}


def test_table(tmp_path, dat, capsys):
    log = make_log(tmp_path, dat)
    assert di.main([str(log)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{18 + 6 + 3} messages on 5 channels")
    rows = table_rows(out)
    c = rows[PREFIX + "COMMAND_0"]
    assert c["type"] == "dat.command_t" and c["count"] == "18"
    assert c["stride"] == "1" and c["gaps"] == "1" and c["missing"] == "2" and c["dup"] == "0"
    # 17 intervals over 0.19 s
    assert math.isclose(float(c["rate_hz"]), 17 / 0.19, abs_tol=0.05)
    assert c["first_s"] == "0.000000" and c["last_s"] == "0.190000"
    t = rows[PREFIX + "TRUTH"]
    assert t["type"] == "dat.truth_t" and t["count"] == "6"
    assert t["stride"] == "10" and t["gaps"] == "1" and t["missing"] == "1"
    hl = rows[PREFIX + "HELLO"]
    assert hl["type"] == "dat.hello_t" and hl["stride"] == "-" and hl["rate_hz"] == "-"
    assert rows[PREFIX + "EVENT"]["type"] == "dat.event_t"
    assert rows[PREFIX + "EVENT"]["gaps"] == "-"  # sparse by nature: no gap analysis
    assert rows["JUNK"]["type"] == "?"
    # natural channel order
    names = list(rows)
    assert names.index(PREFIX + "COMMAND_0") < names.index(PREFIX + "TRUTH")


def test_steps_column_and_json(tmp_path, dat, capsys):
    log = make_log(tmp_path, dat)
    assert di.main([str(log)]) == 0
    rows = table_rows(capsys.readouterr().out)
    assert rows[PREFIX + "COMMAND_0"]["steps"] == "18"
    assert rows[PREFIX + "HELLO"]["steps"] == "-"
    assert di.main([str(log), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["messages"] == 18 + 6 + 3
    ch = doc["channels"]
    assert list(ch)[0] == PREFIX + "COMMAND_0"
    c = ch[PREFIX + "COMMAND_0"]
    assert (c["type"], c["count"], c["steps"], c["stride"], c["missing"], c["dup"]) == \
        ("dat.command_t", 18, 18, 1, 2, 0)
    assert math.isclose(c["rate_hz"], 17 / 0.19, rel_tol=1e-9)
    t = ch[PREFIX + "TRUTH"]
    assert (t["steps"], t["stride"], t["missing"]) == (6, 10, 1)
    h = ch[PREFIX + "HELLO"]
    assert h["steps"] is None and h["rate_hz"] is None and h["count"] == 1
    assert ch["JUNK"]["type"] == "?"
    assert doc["torn_tail_bytes"] == 0


def test_json_counts_a_torn_tail(tmp_path, dat, capsys):
    """A log cut off inside its last event: --json counts the last whole events
    only and gives the bytes left out; stderr warns."""
    log = make_log(tmp_path, dat)
    data = log.read_bytes()
    torn = tmp_path / "torn.lcm"
    torn.write_bytes(data[:-3])
    assert di.main([str(torn), "--json"]) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["messages"] == 18 + 6 + 3 - 1
    assert 3 < doc["torn_tail_bytes"] < len(data)
    assert f"{doc['torn_tail_bytes']} bytes after the last whole event" in out.err


def test_natural_order_and_stats():
    stats = {f"P_SENSOR_{i}": di.ChannelStats(f"P_SENSOR_{i}") for i in (10, 2, 1)}
    for s in stats.values():
        s.add(0, None, None, 1)
    lines = di.format_table(stats).splitlines()[1:]
    assert [l.split()[0] for l in lines] == ["P_SENSOR_1", "P_SENSOR_2", "P_SENSOR_10"]
    s = di.ChannelStats("x")
    s.steps = [0, 1, 2, 2, 5, 4, 5]
    assert s.step_stats() == (1, 1, 2, 2)


def test_decode(tmp_path, dat, capsys):
    log = make_log(tmp_path, dat)
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 18
    d = [json.loads(l) for l in lines]
    assert [x["step"] for x in d] == [k for k in range(20) if k not in (7, 8)]
    assert d[3] == {"run": RUN, "step": 3, "agent": 0, "dim": 2, "u": [0.1 * 3, 0.0, 0.0],
                    "w": [1.0, "nan", 0.0], "status": 0, "saturations": 0, "rejected": 0}
    assert di.main([str(log), "--decode", PREFIX + "HELLO"]) == 0
    h = json.loads(capsys.readouterr().out)
    assert h["neighbor"] == [1, 9] and h["arith"] == "double" and h["num_neighbors"] == 2
    assert di.main([str(log), "--decode", PREFIX + "TRUTH"]) == 0
    t = [json.loads(l) for l in capsys.readouterr().out.splitlines()]
    assert t[1]["x"][1] == [20.0, 20.1, 0.0] and t[1]["n"] == 2
    assert di.main([str(log), "--decode", "JUNK"]) == 1
    assert "unknown fingerprint" in capsys.readouterr().err
    assert di.main([str(log), "--decode", "NOPE"]) == 1


def test_a_truncated_message_of_a_known_type_is_named_as_such(tmp_path, dat, capsys):
    """A known fingerprint that does not decode is not an "unknown fingerprint"
    (the table said "?", --decode named the type unknown)."""
    e = dat.event_t()
    e.run, e.step, e.kind, e.reason = RUN, 0, "start", ""
    log = write_log(tmp_path / "log.lcm", [(1, PREFIX + "EVENT", e.encode()[:12]), (2, PREFIX + "EVENT", e)])
    assert di.main([str(log), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["channels"][PREFIX + "EVENT"]["type"] in ("dat.event_t+dat.event_t (undecodable)",
                                                          "dat.event_t (undecodable)+dat.event_t")
    assert di.main([str(log), "--decode", PREFIX + "EVENT"]) == 1
    assert (f"channel {PREFIX}EVENT: message 0 (log event 0 at byte 0) has dat.event_t's fingerprint but does not decode (12 bytes: "
            "truncated or corrupt)") in capsys.readouterr().err


def test_url_policy():
    assert di.check_url(di.DEFAULT_LCM_URL) == di.DEFAULT_LCM_URL
    assert di.check_url("memq://") == "memq://"
    # no ttl is ttl 0 (as dat-sil takes it); it is opened with ttl=0 spelled out
    assert di.check_url("udpm://239.255.76.67:7667") == "udpm://239.255.76.67:7667?ttl=0"
    assert di.check_url("udpm://239.255.76.67:7667?recv_buf_size=65536") == \
        "udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=0"
    for bad in ("udpm://239.255.76.67:7667?ttl=1", "tcpq://localhost:7700",
                "udpm://239.255.76.67:7667?ttl=0&ttl=1", "udpm://239.255.76.67:7667?ttl="):  # liblcm takes the last ttl
        with pytest.raises(di.ToolError):
            di.check_url(bad)


def test_live_memq(dat):
    import lcm

    lc = lcm.LCM("memq://")
    c = dat.command_t()
    c.run = RUN

    def publish():
        for k in range(3):
            c.step = k
            lc.publish(PREFIX + "COMMAND_1", c.encode())

    ev = di.listen(lc, 0.2, on_ready=publish)
    assert [e.channel for e in ev] == [PREFIX + "COMMAND_1"] * 3
    stats = di.gather(ev)
    s = stats[PREFIX + "COMMAND_1"]
    assert s.count == 3 and s.steps == [0, 1, 2] and s.type_str() == "dat.command_t"


def test_live_ctrl_c_keeps_what_was_heard(dat, monkeypatch, capsys):
    """Ctrl-C while listening stops like lcm-spy: the table of what was heard,
    exit 130 (it was a traceback and no table)."""
    import lcm

    real = lcm.LCM("memq://")
    c = dat.command_t()
    c.run, c.step = RUN, 4

    class InterruptedLC:  # liblcm's object, with Ctrl-C arriving in the second wait
        calls = 0

        def subscribe(self, pattern, handler):
            return real.subscribe(pattern, handler)

        def unsubscribe(self, sub):
            real.unsubscribe(sub)

        def handle_timeout(self, ms):
            self.calls += 1
            if self.calls == 1:
                real.publish(PREFIX + "COMMAND_1", c.encode())
                return real.handle_timeout(ms)
            raise KeyboardInterrupt

    ev = di.listen(InterruptedLC(), 30)
    assert ev.interrupted and [e.channel for e in ev] == [PREFIX + "COMMAND_1"]
    monkeypatch.setattr(di, "listen", lambda _lc, _s, on_ready=None: ev)
    assert di.main(["--live", "--seconds", "30"]) == 130
    out, err = capsys.readouterr()
    assert "dat-inspect: interrupted: what was heard until then (1 messages)" in err
    assert PREFIX + "COMMAND_1" in out


def test_live_ctrl_c_with_the_real_lcm(tmp_path):
    """The real thing: SIGINT to a running `dat-inspect --live` (liblcm's select
    is interrupted: handle_timeout raises OSError, and the KeyboardInterrupt came
    in the cleanup, a traceback and no output) gives the JSON of what was heard
    and exit 130."""
    import signal
    import time
    import select
    p = subprocess.Popen([entry_point("dat-inspect"), "--live", "--seconds", "30", "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = ""
        if select.select([p.stderr], [], [], 20)[0]:  # "listening on ..." once subscribed
            first = p.stderr.readline()
        if "listening on" not in first:
            p.kill()
            pytest.skip(f"dat-inspect --live did not start listening: {first.strip()}")
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=10)
    finally:
        p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "dat-inspect: interrupted: what was heard until then" in err, err
    doc = json.loads(out)
    assert set(doc) == {"messages", "channels"} and isinstance(doc["messages"], int)


def test_json_of_an_empty_log_has_every_key(tmp_path, capsys):
    (tmp_path / "empty.lcm").write_bytes(b"")
    assert di.main([str(tmp_path / "empty.lcm"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"messages": 0, "channels": {}, "torn_tail_bytes": 0,
                                                   "skipped": []}


def test_live_refuses_other_ttl(capsys):
    assert di.main(["--live", "--url", "udpm://239.255.76.67:7667?ttl=1", "--seconds", "0.1"]) == 1
    assert "ttl=0" in capsys.readouterr().err


def test_live_default_url_runs(capsys):
    # listens briefly on the default group with ttl=0; whatever arrives, it must run cleanly
    r = di.main(["--live", "--seconds", "0.3"])
    out, err = capsys.readouterr()
    if r != 0:
        pytest.skip(f"no UDP multicast here: {err.strip()}")
    assert "listening on udpm://239.255.76.67:7667?ttl=0" in err
    assert out.startswith("no messages") or "channel" in out


def test_usage_errors(capsys):
    with pytest.raises(SystemExit) as e:
        di.main([])
    assert e.value.code == 2


def test_console_script(tmp_path, dat):
    log = make_log(tmp_path, dat)
    r = subprocess.run([entry_point("dat-inspect"), str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "dat.truth_t" in r.stdout


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e400", "1e7", "0", "-1"])
def test_live_seconds_that_are_not_a_sane_duration_are_refused(bad, capsys):
    """nan, inf (1e400 is inf) were a traceback after 'listening ... for nan s':
    refused before listening, a usage error (exit 2)."""
    with pytest.raises(SystemExit) as e:
        di.main(["--live", f"--seconds={bad}"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--seconds must be a finite number of seconds, > 0 and at most 1e+06" in err, err
    assert "listening" not in err and "Traceback" not in err


def test_event_t_on_a_mixed_channel_has_no_gaps(tmp_path, dat, capsys):
    """Our dat.event_t (start at 0, end at 2000) on a channel shared with
    another application's payloads: no step analysis (it said stride 1 gaps 1
    missing 2000); on a channel shared with a stepped type, that type's steps only."""
    items = []
    for k, (kind, step) in enumerate((("start", 0), ("end", 2000))):
        e = dat.event_t()
        e.run, e.step, e.kind, e.reason = RUN, step, kind, ""
        items += [(10 * k, PREFIX + "EVENT", e), (10 * k + 1, PREFIX + "EVENT", b"\x07" * 24),
                  (10 * k + 2, "MIX", e)]
    for k in range(5):
        c = dat.command_t()
        c.run, c.step = RUN, k
        items.append((3 + k, "MIX", c))
    items.sort(key=lambda it: it[0])
    log = write_log(tmp_path / "log.lcm", items)
    assert di.main([str(log), "--json"]) == 0
    ch = json.loads(capsys.readouterr().out)["channels"]
    ev = ch[PREFIX + "EVENT"]
    assert set(ev["type"].split("+")) == {"?", "dat.event_t"}
    assert (ev["stride"], ev["gaps"], ev["missing"], ev["dup"], ev["steps"]) == (None,) * 5, ev
    mix = ch["MIX"]
    assert (mix["stride"], mix["gaps"], mix["missing"], mix["dup"], mix["steps"]) == (1, 0, 0, 0, 5), mix
    assert di.main([str(log)]) == 0
    row = table_rows(capsys.readouterr().out)[PREFIX + "EVENT"]
    assert (row["stride"], row["gaps"], row["missing"]) == ("-", "-", "-")


def test_missing_rounds_up_for_a_gap_off_the_stride(tmp_path, dat, capsys):
    """TRUTH every 10 with 20 -> 45: 30 and 40 are missing, 2 (a floor of
    25 / 10 would say 1); 50 -> 80 lacks 60 and 70."""
    items = [(rec["step"], PREFIX + "TRUTH", truth_msg(dat, rec))
             for rec in synthetic_records([0, 10, 20, 45, 50, 80, 90, 100], n=1, p=1)]
    log = write_log(tmp_path / "log.lcm", items)
    assert di.main([str(log), "--json"]) == 0
    t = json.loads(capsys.readouterr().out)["channels"][PREFIX + "TRUTH"]
    assert (t["stride"], t["gaps"], t["missing"]) == (10, 2, 4), t


def test_a_run_directory_and_errors_that_name_the_log(tmp_path, dat, capsys):
    """dat-inspect RUN_DIR reads RUN_DIR/log.lcm (it said 'no such log file');
    --decode's unknown fingerprint names the log."""
    log = make_log(tmp_path, dat)
    assert di.main([str(log)]) == 0
    want = capsys.readouterr().out
    assert di.main([str(tmp_path)]) == 0
    assert capsys.readouterr().out == want
    assert di.main([str(tmp_path), "--decode", "JUNK"]) == 1
    err = capsys.readouterr().err
    assert f"dat-inspect: error: {log}: channel JUNK: message 0 (log event " in err and ") has unknown fingerprint" in err


@pytest.mark.parametrize("extra", [[], ["--decode", PREFIX + "TRUTH"], ["--json"]])
def test_stdout_that_cannot_be_written(tmp_path, dat, extra):
    """stdout on a full disk (here a file size limit: EFBIG, as ENOSPC on
    /dev/full) was a traceback: one line, exit 1."""
    import resource
    import sys

    log = make_log(tmp_path, dat)
    with open(tmp_path / "out.txt", "wb") as out:
        r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.inspect", str(log)] + extra, stdout=out,
                           stderr=subprocess.PIPE, text=True,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)))
    assert r.returncode == 1 and r.stderr == "dat-inspect: error: cannot write stdout: [Errno 27] File too large\n", \
        r.stderr


def _command_log(tmp_path, dat, steps=30):
    items = []
    for k in range(steps):
        c = dat.command_t()
        c.run, c.step, c.agent, c.dim = RUN, k, 0, 2
        items.append((1000 + k, PREFIX + "COMMAND_0", c))
        if k == 20:  # a known fingerprint whose data do not decode
            items.append((1000 + k, PREFIX + "COMMAND_0", c.encode()[:20]))
    return write_log(tmp_path / "log.lcm", items)


def test_an_undecodable_message_is_named_and_salvage_decodes_the_rest(tmp_path, dat, capsys):
    """One corrupt message (a flipped fingerprint byte) ended --decode of the
    whole channel ('message 15 has unknown fingerprint', exit 1), with no
    position in the log, and --salvage did not help. Now the error names its
    log event, byte and the step before it; --salvage skips the undecodable
    ones (one warning line counts them) and prints the rest."""
    from conftest import flip_fingerprint, patch_message

    log = _command_log(tmp_path, dat)
    ev = patch_message(log, PREFIX + "COMMAND_0", 15, flip_fingerprint)
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0"]) == 1
    cap = capsys.readouterr()
    assert cap.err.startswith(f"dat-inspect: error: {log}: channel {PREFIX}COMMAND_0: message 15 (log event {ev.num} "
                              f"at byte {ev.byte}, after step 14) has unknown fingerprint "), cap.err
    assert f"(--salvage skips undecodable messages and decodes the rest)\n" in cap.err
    assert [json.loads(x)["step"] for x in cap.out.splitlines()] == list(range(15))
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0", "--salvage"]) == 0
    cap = capsys.readouterr()
    assert [json.loads(x)["step"] for x in cap.out.splitlines()] == [k for k in range(30) if k != 15]
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"dat-inspect: warning: {log}: channel {PREFIX}COMMAND_0: skipped 2 undecodable message(s) of 31: "
        f"message 15 (log event {ev.num} at byte {ev.byte}, after step 14) has unknown fingerprint "), lines
    assert "; message 21 (log event " in lines[0] and (
        ", after step 20) has dat.command_t's fingerprint but does not decode (20 bytes") in lines[0], lines


def test_an_option_of_the_other_mode_is_a_usage_error(tmp_path, dat, capsys):
    """dat-inspect LOG --seconds 3 read the log and ignored --seconds without a word (so did
    --url without --live, --salvage with --live but no --decode, --json with --decode): each
    is a usage error now, exit 2, naming the option, before anything is read or heard."""
    log = make_log(tmp_path, dat)
    for args, why in (([str(log), "--seconds", "3"], "--seconds applies only with --live"),
                      ([str(log), "--url", di.DEFAULT_LCM_URL], "--url applies only with --live"),
                      (["--live", "--seconds", "0.1", "--salvage"],
                       "--salvage applies to a LOG, or with --live to --decode's undecodable messages"),
                      ([str(log), "--decode", PREFIX + "TRUTH", "--json"],
                       "--json applies only to the table, not with --decode")):
        with pytest.raises(SystemExit) as e:
            di.main(args)
        out, err = capsys.readouterr()
        assert e.value.code == 2 and out == "", (args, out)
        assert f"dat-inspect: error: {why}" in err and "listening" not in err, (args, err)
    assert di.main([str(log), "--decode", PREFIX + "TRUTH", "--salvage"]) == 0  # still fine together
    capsys.readouterr()


# ---------------------------------------------------------------- from a hand mutation audit
def test_repeated_steps_time_span_and_header_line(tmp_path, dat, capsys):
    """A channel whose steps repeat (a resend: steps 0, 10, 10, 20) has 3 distinct steps (what a
    lossless channel must match), not its 4 messages; --json's first_s and last_s are the first
    and last message's time, and the header line gives the log's span from its first event."""
    import datetime
    t0 = 1_700_000_000_250_000
    items = [(t0 + 1_000_000 * j, PREFIX + "TRUTH", truth_msg(dat, rec))
             for j, rec in enumerate(synthetic_records([0, 10, 10, 20], n=2, p=2))]
    h = dat.hello_t()
    h.run, h.agent, h.algorithm, h.dim, h.num_neighbors, h.neighbor, h.arith = RUN, 0, 1, 2, 1, [1], "double"
    items.append((t0 + 500_000, PREFIX + "HELLO", h))
    items.sort(key=lambda it: it[0])
    log = write_log(tmp_path / "log.lcm", items)
    assert di.main([str(log), "--json"]) == 0
    ch = json.loads(capsys.readouterr().out)["channels"]
    t, hl = ch[PREFIX + "TRUTH"], ch[PREFIX + "HELLO"]
    assert (t["count"], t["steps"], t["dup"], t["stride"], t["gaps"]) == (4, 3, 1, 10, 0)
    assert t["first_s"] == 0.0 and t["last_s"] == pytest.approx(3.0, abs=1e-9)
    assert hl["first_s"] == pytest.approx(0.5, abs=1e-9) and hl["last_s"] == pytest.approx(0.5, abs=1e-9)
    assert di.main([str(log)]) == 0
    out = capsys.readouterr().out
    start = datetime.datetime.fromtimestamp(t0 * 1e-6, datetime.timezone.utc).isoformat(timespec="microseconds")
    assert out.splitlines()[0] == f"5 messages on 2 channels, 3.000 s, starting {start}", out
    assert start.endswith(":20.250000+00:00")
    assert table_rows(out)[PREFIX + "TRUTH"]["steps"] == "3"


def test_salvage_keeps_the_one_decodable_message_and_decode_writes_signed_infinities(tmp_path, dat, capsys):
    """--salvage on a channel whose messages are all undecodable but one prints that one (the
    error 'no decodable messages' is for none left); a -inf field is written "-inf", not "inf"."""
    from conftest import flip_fingerprint, patch_message

    items = []
    for k in range(3):
        c = dat.command_t()
        c.run, c.step, c.agent, c.dim = RUN, k, 0, 2
        c.u, c.w = [float("inf"), float("-inf"), float("nan")], [-0.5, 0.0, 0.0]
        items.append((1_700_000_000_000_000 + 1000 * k, PREFIX + "COMMAND_0", c))
    log = write_log(tmp_path / "log.lcm", items)
    patch_message(log, PREFIX + "COMMAND_0", 0, flip_fingerprint)
    patch_message(log, PREFIX + "COMMAND_0", 2, flip_fingerprint)
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0", "--salvage"]) == 0
    cap = capsys.readouterr()
    lines = cap.out.splitlines()
    assert len(lines) == 1, cap
    d = json.loads(lines[0])
    assert d["step"] == 1 and d["u"] == ["inf", "-inf", "nan"] and d["w"] == [-0.5, 0.0, 0.0]
    assert "skipped 2 undecodable message(s) of 3: message 0 " in cap.err and "no decodable" not in cap.err
    patch_message(log, PREFIX + "COMMAND_0", 1, flip_fingerprint)
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0", "--salvage"]) == 1
    assert "no decodable messages on channel DAT_4242_COMMAND_0 (all 3 undecodable)" in capsys.readouterr().err


def test_two_messages_at_the_same_time_have_no_rate(tmp_path, dat, capsys):
    """Two messages logged in the same microsecond (a burst): no rate (null, "-"), not a
    ZeroDivisionError."""
    log = write_log(tmp_path / "log.lcm", [(5, PREFIX + "HELLO", dat.hello_t()), (5, PREFIX + "HELLO", dat.hello_t())])
    assert di.main([str(log), "--json"]) == 0
    h = json.loads(capsys.readouterr().out)["channels"][PREFIX + "HELLO"]
    assert h["count"] == 2 and h["rate_hz"] is None
    assert di.main([str(log)]) == 0
    assert table_rows(capsys.readouterr().out)[PREFIX + "HELLO"]["rate_hz"] == "-"


def test_two_messages_have_a_rate_and_reordered_steps_no_stride(tmp_path, dat, capsys):
    """Two HELLOs 0.5 s apart: 2.0 Hz (a rate needs 2 messages, not 3); COMMAND steps 5, 3, 4
    (reordered): no stride can be inferred (the one difference before the last is -2), so the
    last difference, +1, is neither a gap nor a dup: stride null, gaps 0, dup 1 (it was a
    TypeError comparing with the missing stride)."""
    items = [(1_000_000, PREFIX + "HELLO", dat.hello_t()), (1_500_000, PREFIX + "HELLO", dat.hello_t())]
    for j, k in enumerate((5, 3, 4)):
        c = dat.command_t()
        c.run, c.step = RUN, k
        items.append((1_000_000 + 100 * j, PREFIX + "COMMAND_0", c))
    log = write_log(tmp_path / "log.lcm", sorted(items, key=lambda it: it[0]))
    assert di.main([str(log), "--json"]) == 0
    ch = json.loads(capsys.readouterr().out)["channels"]
    assert ch[PREFIX + "HELLO"]["rate_hz"] == pytest.approx(2.0)
    c = ch[PREFIX + "COMMAND_0"]
    assert (c["stride"], c["gaps"], c["missing"], c["dup"], c["steps"]) == (None, 0, 0, 1, 3), c
    assert di.main([str(log)]) == 0
    rows = table_rows(capsys.readouterr().out)
    assert rows[PREFIX + "HELLO"]["rate_hz"] == "2.0"
    assert (rows[PREFIX + "COMMAND_0"]["stride"], rows[PREFIX + "COMMAND_0"]["dup"]) == ("-", "1")


def test_table_columns_are_aligned_under_their_headers(tmp_path, dat, capsys):
    """channel and type are left-aligned, the numbers right-aligned, each column as wide as its
    widest cell, the header's included (table_rows splits on blanks and so misses this)."""
    import re

    log = make_log(tmp_path, dat)
    assert di.main([str(log)]) == 0
    lines = capsys.readouterr().out.splitlines()[1:]
    assert lines[0].split() == ["channel", "type", "count", "rate_hz", "stride", "gaps", "missing", "dup", "steps",
                                "first_s", "last_s"]

    def cells(line):
        return [(m.start(), m.end()) for m in re.finditer(r"\S+", line)]

    head = cells(lines[0])
    for line in lines[1:]:
        c = cells(line)
        assert len(c) == len(head), line
        assert [s for s, _ in c[:2]] == [s for s, _ in head[:2]], (line, lines[0])
        assert [e for _, e in c[2:]] == [e for _, e in head[2:]], (line, lines[0])
    # the header's rate_hz is wider than any rate ("89.5"): its column is 7 wide
    assert head[3][1] - head[2][1] == 2 + len("rate_hz")


def test_decode_of_a_channel_not_in_the_log_lists_the_channels_in_natural_order(tmp_path, dat, capsys):
    items = []
    for agent in (10, 2):
        c = dat.command_t()
        c.run, c.agent = RUN, agent
        items.append((agent, f"{PREFIX}COMMAND_{agent}", c))
    log = write_log(tmp_path / "log.lcm", sorted(items, key=lambda it: it[0]))
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_1"]) == 1
    assert capsys.readouterr().err == (f"dat-inspect: error: no messages on channel {PREFIX}COMMAND_1 "
                                       f"(channels: {PREFIX}COMMAND_2, {PREFIX}COMMAND_10)\n")


def test_listen_puts_back_the_sigint_handler_and_unsubscribes(dat):
    """After listening, Ctrl-C is the caller's again (not the flag of a loop that has ended),
    and what is published afterwards is not added to what was heard."""
    import signal

    import lcm

    lc = lcm.LCM("memq://")

    def mine(_sig, _frame):
        pass

    before = signal.signal(signal.SIGINT, mine)
    try:
        ev = di.listen(lc, 0.05)
        assert signal.getsignal(signal.SIGINT) is mine
    finally:
        signal.signal(signal.SIGINT, before)
    assert list(ev) == [] and not ev.interrupted
    lc.publish(PREFIX + "COMMAND_1", dat.command_t().encode())
    lc.handle_timeout(50)
    assert list(ev) == []


class FailingLC:
    """An lcm.LCM whose handle_timeout fails as liblcm's does on a socket error (an OSError)."""
    calls = 0

    def subscribe(self, pattern, handler):
        return "sub"

    def unsubscribe(self, sub):
        pass

    def handle_timeout(self, ms):
        self.calls += 1
        raise OSError(5, "Input/output error")


def test_listen_passes_on_a_bus_error_that_is_not_ctrl_c():
    """handle_timeout failing without a Ctrl-C (a socket error) is not silence: the OSError goes on."""
    lc = FailingLC()
    with pytest.raises(OSError, match="Input/output error"):
        di.listen(lc, 0.5)
    assert lc.calls == 1


def test_log_and_live_together_is_a_usage_error(tmp_path, dat, capsys):
    log = make_log(tmp_path, dat)
    with pytest.raises(SystemExit) as e:
        di.main([str(log), "--live", "--url", "memq://", "--seconds", "0.05"])
    out, err = capsys.readouterr()
    assert e.value.code == 2 and out == "" and "dat-inspect: error: give either LOG or --live" in err, err
    assert "listening" not in err


def test_live_decode_takes_salvage_and_seconds_up_to_the_limit(monkeypatch, capsys):
    """--live --decode CH --salvage is no usage error (the undecodable ones heard are skipped);
    --seconds 1e6, the limit itself, is taken (1e6 + 0.5 is not)."""
    assert di.main(["--live", "--url", "memq://", "--seconds", "0.05", "--decode", PREFIX + "TRUTH",
                    "--salvage"]) == 1
    err = capsys.readouterr().err
    assert err.endswith(f"dat-inspect: error: no messages on channel {PREFIX}TRUTH (channels: none)\n"), err
    heard = []
    monkeypatch.setattr(di, "listen", lambda _lc, s, on_ready=None: heard.append(s) or di.Heard())
    assert di.main(["--live", "--url", "memq://", "--seconds", "1e6", "--json"]) == 0
    assert heard == [1e6] and json.loads(capsys.readouterr().out) == {"messages": 0, "channels": {}}
    with pytest.raises(SystemExit) as e:
        di.main(["--live", "--url", "memq://", "--seconds", "1000000.5"])
    assert e.value.code == 2 and heard == [1e6]
    capsys.readouterr()


def test_an_empty_log_is_no_messages(tmp_path, capsys):
    (tmp_path / "empty.lcm").write_bytes(b"")
    assert di.main([str(tmp_path / "empty.lcm")]) == 0
    assert capsys.readouterr() == ("no messages\n", "")


def test_a_bus_error_while_listening_is_one_line_not_a_traceback(monkeypatch, capsys):
    """liblcm's handle_timeout failing while dat-inspect --live listens (an OSError: a socket
    error) was a traceback: one line naming the URL and why, exit 1, no table."""
    import lcm

    monkeypatch.setattr(lcm, "LCM", lambda url: FailingLC())
    assert di.main(["--live", "--url", "memq://", "--seconds", "5"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err, (out, err)
    assert err.splitlines() == ["listening on memq:// for 5 s ...",
                                "dat-inspect: error: cannot receive from LCM memq://: Input/output error"], err


def test_json_names_each_skipped_stretch_by_its_byte_and_length(tmp_path, capsys):
    """--json --salvage: 'skipped' is [{byte: where the damage starts, bytes: how long it is}];
    here event 1 (49 bytes, at byte 39) has a broken sync word and is skipped whole."""
    log = write_log(tmp_path / "log.lcm", [(1, "A", b"x" * 10), (2, "A", b"y" * 20), (3, "A", b"z" * 5)])
    data = bytearray(log.read_bytes())
    assert len(data) == 39 + 49 + 34 and data[39:43] == b"\xed\xa1\xda\x01"
    data[39] ^= 0xFF
    log.write_bytes(bytes(data))
    assert di.main([str(log), "--json", "--salvage"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["skipped"] == [{"byte": 39, "bytes": 49}] and doc["messages"] == 2, doc
    assert doc["channels"]["A"]["count"] == 2


def test_an_undecodable_message_after_step_0_says_after_step_0(tmp_path, dat, capsys):
    """The step before a bad message is named when it is 0 too (step 0 is a step, not none)."""
    from conftest import flip_fingerprint, patch_message

    log = _command_log(tmp_path, dat, steps=3)
    ev = patch_message(log, PREFIX + "COMMAND_0", 1, flip_fingerprint)
    assert di.main([str(log), "--decode", PREFIX + "COMMAND_0"]) == 1
    assert (f"channel {PREFIX}COMMAND_0: message 1 (log event {ev.num} at byte {ev.byte}, after step 0) has unknown "
            "fingerprint ") in capsys.readouterr().err


def test_a_mixed_channel_lists_its_most_common_type_first(tmp_path, dat):
    """The type column of a channel with several types lists them by count, the most common
    first: 3 HELLO and 1 COMMAND is dat.hello_t+dat.command_t (the other way round for 1 and 3)."""
    for hellos, commands, want in ((3, 1, "dat.hello_t+dat.command_t"), (1, 3, "dat.command_t+dat.hello_t")):
        items = [(k, "MIX", dat.hello_t()) for k in range(hellos)]
        items += [(10 + k, "MIX", dat.command_t()) for k in range(commands)]
        log = write_log(tmp_path / "log.lcm", items)
        stats = di.gather(di.read_log(log))
        assert stats["MIX"].type_str() == want and stats["MIX"].count == 4


def test_listen_from_a_thread_other_than_the_main_one(dat):
    """listen in another thread (signal handlers can be set from the main thread only) hears
    what is published and leaves the SIGINT handler alone."""
    import signal
    import threading

    import lcm

    lc = lcm.LCM("memq://")
    c = dat.command_t()
    c.run, c.step = RUN, 3
    before = signal.getsignal(signal.SIGINT)
    got = []

    def run():
        try:
            got.append(di.listen(lc, 0.1, on_ready=lambda: lc.publish(PREFIX + "COMMAND_1", c.encode())))
        except Exception as e:  # reported below
            got.append(e)

    t = threading.Thread(target=run)
    t.start()
    t.join(10)
    assert len(got) == 1 and not isinstance(got[0], Exception), got
    assert [e.channel for e in got[0]] == [PREFIX + "COMMAND_1"] and not got[0].interrupted
    assert signal.getsignal(signal.SIGINT) is before
