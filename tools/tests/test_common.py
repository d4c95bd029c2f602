import os
import re
import subprocess
import sys

from conftest import entry_point, synthetic_records, write_truth_log
from dat_tools import _common


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", _common.ENV_LCM_PYTHON)}
    env.update(extra)
    return env


def test_finds_generated_types_without_pythonpath(tmp_path):
    code = "from dat_tools._common import load_dat_types as l; print(l().__file__)"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=clean_env(),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(_common.FALLBACK_GEN_PY / "dat" / "__init__.py")


def test_env_override_and_clear_error(tmp_path, dat):
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([0, 10]))
    r = subprocess.run([entry_point("dat-export"), str(log)], env=clean_env(DAT_LCM_PYTHON=str(tmp_path / "none")),
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "generated Python LCM types" in r.stderr and "make lcm-gen" in r.stderr
    r = subprocess.run([entry_point("dat-export"), str(log)],
                       env=clean_env(DAT_LCM_PYTHON=str(_common.FALLBACK_GEN_PY)), capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.count("\n") == 3


def test_channel_names():
    assert _common.split_channel("DAT_1234_SENSOR_12") == ("DAT_1234_", "SENSOR_12")
    assert _common.split_channel("DAT_1234_TRUTH") == ("DAT_1234_", "TRUTH")
    assert _common.split_channel("TRUTH") == ("", "TRUTH")
    assert _common.split_channel("FOO") == (None, "FOO")


def test_stride_and_gaps():
    assert _common.infer_stride([0, 10, 20, 30, 35]) == 10
    assert _common.infer_stride([0, 10, 15]) == 10
    assert _common.infer_stride([0, 10, 30]) == 10
    assert _common.infer_stride([0, 1, 2, 3, 10, 11, 12]) == 1
    assert _common.infer_stride([5]) is None
    assert _common.step_gaps([0, 10, 30, 40], 10) == [(10, 30)]
    # ties: the smallest difference (5 and 10 twice each; the final difference left out)
    assert _common.infer_stride([0, 5, 10, 20, 30, 31]) == 5
    # a difference of stride + 1 is a gap (steps need not be multiples of the stride)
    assert _common.step_gaps([0, 10, 21, 31], 10) == [(10, 21)]


def test_registry_covers_all_types(dat):
    reg = _common.type_registry()
    names = sorted(_common.type_name(c) for c in reg.values())
    # every type of the wire contract (lcm_types/*.lcm), and nothing else
    import re
    from pathlib import Path
    contract = sorted(
        "dat." + re.search(r"^\s*struct\s+(\w+)", p.read_text(), re.M).group(1)
        for p in (Path(__file__).resolve().parents[2] / "lcm_types").glob("*.lcm"))
    assert len(contract) >= 7 and "dat.truth_t" in contract and "dat.rtstats_t" in contract
    assert names == contract
    f = dat.filter_t()
    f.run, f.step, f.agent, f.dim, f.w = 3, 9, 1, 2, [0.25, -1.5, 0.0]
    cls, m = _common.decode(reg, f.encode())
    assert cls is dat.filter_t
    assert _common.msg_to_dict(m) == {"run": 3, "step": 9, "agent": 1, "dim": 2, "w": [0.25, -1.5, 0.0]}
    assert _common.flatten({"a": 1, "b": [[1, 2], [3, 4]]}) == [("a", 1), ("b_0_0", 1), ("b_0_1", 2),
                                                               ("b_1_0", 3), ("b_1_1", 4)]
    assert _common.decode(reg, f.encode()[:12]) == (dat.filter_t, None)  # truncated: known type, no message
    assert _common.decode(reg, b"\x00" * 12) == (None, None)  # unknown fingerprint


def test_read_log_names_a_torn_last_event(tmp_path, dat, capsys):
    """A log cut off in the middle of its last event (a crash or full disk while
    the logger wrote) is read up to its last whole event, and a warning on stderr
    says how many bytes were left out and where; a whole log gives no warning."""
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records(range(0, 50, 10)))
    whole = _common.read_log(path)
    assert len(whole) == 5
    assert capsys.readouterr().err == ""
    data = path.read_bytes()
    torn = tmp_path / "torn.lcm"
    torn.write_bytes(data[:-7])  # the last event loses its last 7 bytes
    events = _common.read_log(torn)
    assert events == whole[:4]
    err = capsys.readouterr().err
    m = re.search(r"warning: .*torn\.lcm: (\d+) bytes after the last whole event \(byte (\d+)\)", err)
    assert m, err
    assert err.endswith(" are not a whole event (the log was cut off while being written); read 4 events\n"), err
    tail, end = int(m.group(1)), int(m.group(2))
    # the fifth event starts at `end`: an event is a 28-byte header (sync word, event
    # number, timestamp, channel and data lengths), then its channel and data
    last = whole[4]
    assert end == len(data) - (28 + len(last.channel) + len(last.data))
    assert data[end:end + 4] == b"\xed\xa1\xda\x01"  # the LCM log's event sync word
    assert tail == len(last.channel) + len(last.data) + 28 - 7
    assert events.torn_tail_bytes == tail and whole.torn_tail_bytes == 0
    assert _common.read_log(torn, warn=False) == whole[:4]
    assert capsys.readouterr().err == ""


def _event_offsets(data):
    """Byte offsets of the events of a whole log (each: 28-byte header, channel, data)."""
    import struct
    offs, off = [], 0
    while off < len(data):
        offs.append(off)
        clen, dlen = struct.unpack_from(">ii", data, off + 20)
        off += 28 + clen + dlen
    return offs


def test_damage_in_the_middle_is_an_error_naming_the_byte(tmp_path, dat, capsys):
    """A bad header with whole events after it is not a torn tail (liblcm's reader
    stopped there and the tools read half the run as the whole): it is an error
    naming the byte and the next header; --salvage skips it and reads on."""
    import pytest
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records(range(0, 100, 10)))
    data = bytearray(path.read_bytes())
    offs = _event_offsets(data)
    whole = _common.read_log(path)
    assert len(whole) == len(offs) == 10
    bad = tmp_path / "mid.lcm"
    data[offs[4]:offs[4] + 4] = b"XXXX"  # event 4's sync word
    bad.write_bytes(data)
    with pytest.raises(_common.ToolError) as e:
        _common.read_log(bad)
    assert str(e.value) == (f"{bad}: corrupt log at byte {offs[4]}, after 4 whole events (no event sync word); "
                            f"{len(data) - offs[4]} bytes follow, with the next event header at byte {offs[5]} "
                            "(--salvage skips the damage and reads on)")
    events = _common.read_log(bad, salvage=True)
    assert events == whole[:4] + whole[5:] and events.skipped == ((offs[4], offs[5] - offs[4]),)
    assert f"corrupt at byte {offs[4]} after 4 whole events (no event sync word); skipped {offs[5] - offs[4]} bytes " \
        "to the next event header\n" in capsys.readouterr().err
    r = subprocess.run([entry_point("dat-export"), str(bad)], capture_output=True, text=True)
    assert r.returncode == 1 and "corrupt log at byte" in r.stderr, r.stderr


def test_a_huge_data_length_is_damage_not_a_crash(tmp_path, dat):
    """A data length of 0x7fffffff in the middle (liblcm's reader crashed on it,
    SIGSEGV) is damage like any other; at the last event it is a torn tail."""
    import struct
    import pytest
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records(range(0, 50, 10)))
    data = bytearray(path.read_bytes())
    offs = _event_offsets(data)
    mid = bytearray(data)
    struct.pack_into(">i", mid, offs[2] + 24, 0x7FFFFFFF)
    (tmp_path / "mid.lcm").write_bytes(mid)
    with pytest.raises(_common.ToolError, match=rf"corrupt log at byte {offs[2]}, after 2 whole events"):
        _common.read_log(tmp_path / "mid.lcm")
    last = bytearray(data)
    struct.pack_into(">i", last, offs[4] + 24, 0x7FFFFFFF)
    (tmp_path / "last.lcm").write_bytes(last)
    events = _common.read_log(tmp_path / "last.lcm", warn=False)
    assert len(events) == 4 and events.torn_tail_bytes == len(data) - offs[4]


def test_a_log_cut_inside_its_first_event_says_so(tmp_path, dat):
    import pytest
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records([0, 10]))
    (tmp_path / "cut.lcm").write_bytes(path.read_bytes()[:30])
    with pytest.raises(_common.ToolError, match=r"cut\.lcm: no whole event: 30 bytes of a first event that was cut off"):
        _common.read_log(tmp_path / "cut.lcm")
    (tmp_path / "text.lcm").write_text("hello, not a log\n")
    with pytest.raises(_common.ToolError, match=r"text\.lcm: not an LCM log"):
        _common.read_log(tmp_path / "text.lcm")
    (tmp_path / "empty.lcm").write_bytes(b"")
    assert _common.read_log(tmp_path / "empty.lcm") == []


def _close_stdout():
    os.close(1)


def test_tools_with_stdout_closed(tmp_path, dat):
    """`tool >&-` (cron, a daemon, make sil >&-): Python makes sys.stdout None, and every tool
    crashed with "AttributeError: 'NoneType' object has no attribute 'write'" (so make sil and
    make batch stopped at dat-gains). Now a tool whose stdout is only a report (dat-gains,
    dat-export -o FILE) does its work and the report goes nowhere; one whose data goes to
    stdout (dat-export without -o, dat-inspect) says it cannot write it, exit 1, as
    dat-scenario --json does, instead of losing the data with exit 0."""
    log = tmp_path / "log.lcm"
    write_truth_log(log, dat, synthetic_records(range(0, 50, 10)))
    csv = tmp_path / "t.csv"
    gains_json = os.path.join(os.path.dirname(__file__), "data", "paper-case1.json")

    def closed(args):
        return subprocess.run([entry_point(args[0]), *args[1:]], stderr=subprocess.PIPE, text=True,
                              preexec_fn=_close_stdout, timeout=120)
    for args in (["dat-export", str(log), "-o", str(csv)], ["dat-gains", "--json", gains_json]):
        res = closed(args)
        assert res.returncode == 0 and "Traceback" not in res.stderr, (args, res.stderr)
    assert csv.read_text().startswith("t,")
    for args, hint in ((["dat-export", str(log)], "the CSV goes there; -o FILE writes it to a file"),
                       (["dat-inspect", str(log)], "the table or the messages go there")):
        res = closed(args)
        assert res.returncode == 1, (args, res.stderr)
        assert res.stderr == f"{args[0]}: error: cannot write stdout: it is closed ({hint})\n", res.stderr


def test_ctrl_c_is_one_line_and_exit_130(capsys):
    def interrupted(argv):
        raise KeyboardInterrupt
    assert _common.run_main("dat-x", interrupted, []) == 130
    out, err = capsys.readouterr()
    assert err == "\ndat-x: interrupted\n" and out == ""


def test_ctrl_c_while_a_tool_is_still_importing(tmp_path):
    """The console scripts import numpy and matplotlib (up to ~0.6 s) before run_main: a Ctrl-C
    then was a 30-line traceback of the import. _cli sets its handler before the import. Here a
    module that sends itself SIGINT while it is imported stands in for the slow import."""
    import signal
    (tmp_path / "slow_tool.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(0.5)\n"
        "def main():\n    return 0\n")
    # started with SIGINT at its default action (set here: the tests themselves may run with it
    # ignored, `make test &` in a script, and a child inherits that)
    res = subprocess.run([sys.executable, "-c", "from dat_tools import _cli; _cli._run('dat-x', 'slow_tool')"],
                         capture_output=True, text=True, timeout=60,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                         env=dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"))
    assert res.returncode == 130 and res.stderr == "\ndat-x: interrupted\n", res.stderr
    # started with SIGINT ignored (`tool &` in a script): it stays ignored, the tool runs to its end
    res = subprocess.run([sys.executable, "-c", "from dat_tools import _cli; import sys; "
                          "sys.exit(_cli._run('dat-x', 'slow_tool'))"],
                         capture_output=True, text=True, timeout=60,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
                         env=dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"))
    assert res.returncode == 0 and res.stderr == "", res.stderr
    # every console script goes through _cli (a new one that did not would import unguarded)
    for name in ("dat-export", "dat-plot", "dat-inspect", "dat-gains", "dat-summary"):
        assert "from dat_tools._cli import" in open(entry_point(name)).read(), name


def test_help_is_the_whole_module_doc():
    """--help was the docstring's first line only: what a tool reads and prints and its exit
    status were in the source alone.  Now each tool's --help (stdout, exit 0) carries every
    paragraph of its docstring after the usage block, the last one included."""
    import importlib
    for tool in ("export", "gains", "inspect", "plot", "summary"):
        mod = importlib.import_module(f"dat_tools.{tool}")
        r = subprocess.run([entry_point(f"dat-{tool}"), "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", (tool, r.stderr)
        paras = mod.__doc__.strip("\n").split("\n\n")
        assert paras[0] in r.stdout, tool
        assert paras[-1].strip() in r.stdout, (tool, paras[-1])
        body = [p for p in paras[1:] if not p.startswith("    ")]
        assert all(p in r.stdout for p in body), tool
    r = subprocess.run([entry_point("dat-gains"), "--help"], capture_output=True, text=True)
    assert "Verdict and exit status" in r.stdout and "exit 2" in r.stdout


def test_an_input_that_is_not_a_regular_file_is_named_as_such(tmp_path, dat, capsys):
    """`dat-export /dev/null` said "/dev/null: no such log file", though it exists (a
    character device); so did dat-inspect and dat-plot (read_log), and dat-gains for a
    scenario; dat-summary read it as an "empty file" (and /dev/zero without end).  Now each
    says what it is, "not a regular file (...)", with the tool's error status, and a named
    pipe given as a log is refused before it is opened (mmap needs a file; it would block)."""
    from dat_tools import export, gains, inspect, plot, summary

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    run_dir = tmp_path / "run"
    (run_dir / "log.lcm").mkdir(parents=True)
    plot_out = ["--out", str(tmp_path / "figs")]
    for tool, args, rc in ((export, [], 1), (inspect, [], 1), (plot, plot_out, 1)):
        for path, what in (("/dev/null", "/dev/null: not a regular file (a character device), not a log file"),
                           (str(fifo), f"{fifo}: not a regular file (a named pipe), not a log file"),
                           (str(run_dir), f"{run_dir / 'log.lcm'}: not a regular file (a directory), not a log "
                                          f"file (in the directory {run_dir})")):
            assert tool.main([path, *args]) == rc, (tool, path)
            err = capsys.readouterr().err
            assert err.endswith(f": error: {what}\n") and "no such" not in err, (tool, err)
    assert not (tmp_path / "figs").exists()
    assert summary.main(["/dev/null"]) == 1
    assert "/dev/null: not a regular file (a character device); expected an SIL run's summary.json" \
        in capsys.readouterr().err
    for args, what in ((["/dev/null"], "not a scenario file"), (["--json", "/dev/null"], "not a scenario JSON file")):
        assert gains.main(args) == 2, args
        assert capsys.readouterr().err == \
            f"dat-gains: error: /dev/null: not a regular file (a character device), {what}\n", args


# ---------------------------------------------------------------- from a hand mutation audit (read_log)
def test_event_header_lengths_are_checked_as_liblcm_checks_them(tmp_path, dat, capsys):
    """liblcm's reader (lcm/eventlog.c) takes a channel length of 1..999 and a data length >= 0;
    anything else in a header with whole events after it is damage at that header's byte, named
    by what is wrong (not an event with an empty channel, nor a negative data length that moves
    the read backwards, nor a length read unsigned and so 'an event of 4294967322 bytes')."""
    import struct
    import pytest
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records(range(0, 30, 10)))
    data = path.read_bytes()
    offs = _event_offsets(data)
    whole = _common.read_log(path)
    # (the data length that points back at the header itself comes last: read as an event, it
    # would leave the reader on the same byte for ever)
    for field, value, why in ((20, 0, "channel length 0"), (20, -1, "channel length -1"),
                              (20, 1000, "channel length 1000"), (24, -1, "data length -1"),
                              (24, -(28 + len(whole[1].channel)), f"data length -{28 + len(whole[1].channel)}")):
        bad = bytearray(data)
        struct.pack_into(">i", bad, offs[1] + field, value)
        p = tmp_path / "bad.lcm"
        p.write_bytes(bad)
        with pytest.raises(_common.ToolError) as e:
            _common.read_log(p)
        assert str(e.value).startswith(f"{p}: corrupt log at byte {offs[1]}, after 1 whole events ({why}); "
                                       f"{len(data) - offs[1]} bytes follow, with the next event header at "
                                       f"byte {offs[2]} "), (why, str(e.value))
        events = _common.read_log(p, salvage=True, warn=False)
        assert events == [whole[0], whole[2]] and events.skipped == ((offs[1], offs[2] - offs[1]),), why
    # the limits themselves are whole events: channel names of 1 and of 999 bytes
    from conftest import write_log
    payload = dat.hello_t().encode()
    edge = write_log(tmp_path / "edge.lcm", [(1, "A", payload), (2, "B" * 999, payload), (3, "C", payload)])
    events = _common.read_log(edge)
    assert [ev.channel for ev in events] == ["A", "B" * 999, "C"] and events.torn_tail_bytes == 0
    assert capsys.readouterr().err == ""



def test_a_log_of_fewer_bytes_than_the_sync_word_is_a_cut_first_event(tmp_path):
    """1 to 3 bytes that begin the sync word are a log cut off in its first event (a logger killed
    at once), as 30 bytes are; 3 bytes that do not are not an LCM log."""
    import pytest
    for k in (1, 2, 3):
        p = tmp_path / f"cut{k}.lcm"
        p.write_bytes(b"\xed\xa1\xda\x01"[:k])
        with pytest.raises(_common.ToolError, match=rf"cut{k}\.lcm: no whole event: {k} bytes of a first event "
                                                    "that was cut off"):
            _common.read_log(p)
    (tmp_path / "abc.lcm").write_bytes(b"abc")
    with pytest.raises(_common.ToolError, match=r"abc\.lcm: not an LCM log"):
        _common.read_log(tmp_path / "abc.lcm")


def test_salvage_finds_a_header_that_starts_within_a_header_length_of_the_damage(tmp_path, dat):
    """10 bytes of garbage before event 2 (a write cut short, then the logger went on): the next
    header is 10 bytes on, inside what a header's 28 bytes would span; --salvage skips just the
    10 bytes and loses no event."""
    import pytest
    path = write_truth_log(tmp_path / "whole.lcm", dat, synthetic_records(range(0, 50, 10)))
    data = path.read_bytes()
    offs = _event_offsets(data)
    whole = _common.read_log(path)
    bad = tmp_path / "bad.lcm"
    bad.write_bytes(data[:offs[2]] + b"GARBAGE..." + data[offs[2]:])
    with pytest.raises(_common.ToolError, match=rf"corrupt log at byte {offs[2]}, after 2 whole events \(no event "
                                                rf"sync word\); .* next event header at byte {offs[2] + 10} "):
        _common.read_log(bad)
    events = _common.read_log(bad, salvage=True, warn=False)
    assert [ev.data for ev in events] == [ev.data for ev in whole] and events.skipped == ((offs[2], 10),)



def test_a_channel_name_that_is_not_utf8_is_read_with_a_replacement_character(tmp_path, dat, capsys):
    """A damaged byte in a channel name (0xff) is not a UnicodeDecodeError traceback: the channel is
    read with U+FFFD in its place, and dat-inspect lists it."""
    from conftest import write_log
    from dat_tools import inspect as di
    path = write_log(tmp_path / "log.lcm", [(1, "JUNKX", b"\x01" * 16), (2, "JUNKY", b"\x02" * 16)])
    data = bytearray(path.read_bytes())
    k = data.index(b"JUNKX")
    data[k + 4] = 0xFF
    path.write_bytes(bytes(data))
    assert [ev.channel for ev in _common.read_log(path)] == ["JUNK\ufffd", "JUNKY"]
    assert di.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "JUNK\ufffd" in out and "JUNKY" in out


def test_the_stride_of_two_steps_is_their_difference(tmp_path, dat):
    """With two steps the one difference is the stride (the final one is left out only when there
    are at least two): TRUTH 10, 20 is stride 10 with TRUTH(0) lost, not 'no stride'."""
    assert _common.infer_stride([0, 10]) == 10
    log = write_truth_log(tmp_path / "log.lcm", dat, synthetic_records([10, 20]))
    r = subprocess.run([entry_point("dat-export"), str(log)], capture_output=True, text=True)
    assert r.returncode == 1 and "larger than the stride 10 (truth_every), about 1 message(s) lost: start->10" \
        in r.stderr, r.stderr


def test_the_undecodable_warning_names_the_first_three_and_marks_more(tmp_path, dat, capsys):
    """--salvage's one warning line names the first 3 undecodable messages; " ..." follows only
    when there are more (3 of 6 bad: all named, no " ..."; 4: the first 3 and " ...")."""
    from conftest import PREFIX, RUN, flip_fingerprint, patch_message, write_log
    from dat_tools import inspect

    items = []
    for k in range(6):
        c = dat.command_t()
        c.run, c.step = RUN, k
        items.append((1000 + k, PREFIX + "COMMAND_0", c))
    log = write_log(tmp_path / "log.lcm", items)
    for k in (0, 2, 4):
        patch_message(log, PREFIX + "COMMAND_0", k, flip_fingerprint)

    def warning():
        assert inspect.main([str(log), "--decode", PREFIX + "COMMAND_0", "--salvage"]) == 0
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1, lines
        return lines[0]

    w = warning()
    named = [int(m) for m in re.findall(r"message (\d+) \(log event", w)]
    assert w.count("undecodable message(s) of 6") == 1 and "skipped 3 " in w and named == [0, 2, 4], w
    assert not w.endswith(" ..."), w
    patch_message(log, PREFIX + "COMMAND_0", 1, flip_fingerprint)
    w = warning()
    named = [int(m) for m in re.findall(r"message (\d+) \(log event", w)]
    assert "skipped 4 undecodable message(s) of 6: " in w and named == [0, 1, 2] and w.endswith(" ..."), w


def test_a_buffered_stdout_that_cannot_be_written_is_one_line(tmp_path):
    """With stdout block-buffered (a user's shell: no PYTHONUNBUFFERED, which the test
    environment may set, making every write fail at once), a short output only fails when
    run_main flushes it: still 'cannot write stdout', exit 1, not the interpreter's
    'Exception ignored ... OSError' at exit with status 120."""
    import json
    import resource

    (tmp_path / "summary.json").write_text(json.dumps({"scenario": "x", "max_pos_err": 1, "max_vel_err": 1,
                                                       "dat_achieved": True, "rtf": 1}))
    (tmp_path / "empty.lcm").write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    for mod, prog, arg in (("dat_tools.summary", "dat-summary", tmp_path), ("dat_tools.inspect", "dat-inspect",
                                                                             tmp_path / "empty.lcm")):
        with open(tmp_path / "out.txt", "wb") as out:
            r = subprocess.run([sys.executable, "-B", "-m", mod, str(arg)], stdout=out, stderr=subprocess.PIPE,
                               text=True, env=env,
                               preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)))
        assert (r.returncode, r.stderr) == (1, f"{prog}: error: cannot write stdout: [Errno 27] File too large\n"), \
            (mod, r.returncode, r.stderr)
