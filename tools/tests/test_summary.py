import json
import subprocess

from conftest import entry_point
from dat_tools import summary

GOOD = {"scenario": "paper-case1", "algorithm": 1, "n": 10, "p": 2, "dt": 0.001, "duration": 20.0,
        "steps": 20000, "wall_s": 3.9, "rtf": 5.123, "max_pos_err": 4.8213e-4, "max_vel_err": 0.02991,
        "dat_achieved": True, "max_sum_drift": 1e-12, "saturations": 0}


def write(tmp_path, d, name="summary.json"):
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else json.dumps(d))
    return p


def test_line(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert out == ("result: scenario=paper-case1 max_pos_err=4.82e-04 max_vel_err=2.99e-02 "
                   "dat_achieved=true rtf=5.1\n")


def test_arith_status_and_no_window(tmp_path, capsys):
    """arith is shown; a failed run shows its status, and null errors (the run
    stopped before its error window) are n/a, not a number and not an error."""
    p = write(tmp_path, dict(GOOD, arith="fixed", status="ok"))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out.startswith("result: scenario=paper-case1 arith=fixed max_pos_err=4.82e-04 ")
    p = write(tmp_path, dict(GOOD, arith="double", status="agent error", max_pos_err=None, max_vel_err=None,
                             dat_achieved=False))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out == ('result: scenario=paper-case1 arith=double status="agent error" '
                                       "max_pos_err=n/a max_vel_err=n/a dat_achieved=false rtf=5.1\n")


def test_saturations_and_a_continuous_input_model_are_on_the_line(tmp_path, capsys):
    """A fixed-point run that clamped values says how many (its figures are not
    the unclamped algorithm's; the line used to read like a clean run), and a
    scenario with inputs = continuous says so after arith; 0 saturations and
    the default held model add nothing."""
    p = write(tmp_path, dict(GOOD, arith="fixed", saturations=12, inputs="continuous"))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out == ("result: scenario=paper-case1 arith=fixed inputs=continuous "
                                       "max_pos_err=4.82e-04 max_vel_err=2.99e-02 saturations=12 "
                                       "dat_achieved=true rtf=5.1\n")
    p = write(tmp_path, dict(GOOD, inputs="held"))
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert "saturations=" not in out and "inputs=" not in out
    for bad in (dict(GOOD, saturations="12"), dict(GOOD, saturations=1.5), dict(GOOD, inputs=1)):
        assert summary.main([str(write(tmp_path, bad))]) == 1
        assert "must be" in capsys.readouterr().err


def test_a_run_stopped_inside_its_window_says_over_how_much(tmp_path, capsys):
    """A run stopped at 6 s of 8 (window 5 s from 3 s): its maxima are over 3 of
    the 5 s; the line says window=3.00/5.00s, a complete window says nothing."""
    p = write(tmp_path, dict(GOOD, status="agent died", dat_achieved=False, error_window_s=5.0,
                             error_window_done_s=3.0, steps_done=18000))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out == ('result: scenario=paper-case1 status="agent died" max_pos_err=4.82e-04 '
                                       "max_vel_err=2.99e-02 window=3.00/5.00s dat_achieved=false rtf=5.1\n")
    p = write(tmp_path, dict(GOOD, error_window_s=5.0, error_window_done_s=5.0, steps_done=20000))
    assert summary.main([str(p)]) == 0
    assert "window=" not in capsys.readouterr().out
    # a completed run whose error_window is not a whole number of periods (0.5004 s at 1 ms: 500 steps)
    p = write(tmp_path, dict(GOOD, error_window_s=0.5004, error_window_done_s=0.5, steps_done=20000))
    assert summary.main([str(p)]) == 0
    assert "window=" not in capsys.readouterr().out


def test_launcher_written_summary(tmp_path, capsys):
    """dat-sil writes the summary of a run whose plant wrote none (stopped, killed): no arith,
    null errors and rtf; the line says so with n/a, and a string rtf is still refused."""
    d = {"scenario": "paper-case1", "status": "plant silent", "written_by": "dat-sil (the plant wrote no summary)",
         "rtf": None, "max_pos_err": None, "max_vel_err": None, "dat_achieved": False,
         "error": "the plant (pid 1) went silent"}
    assert summary.main([str(write(tmp_path, d))]) == 0
    assert capsys.readouterr().out == ('result: scenario=paper-case1 status="plant silent" max_pos_err=n/a '
                                       "max_vel_err=n/a dat_achieved=false rtf=n/a\n")
    assert summary.main([str(write(tmp_path, dict(d, rtf="fast")))]) == 1
    assert "'rtf' must be a number" in capsys.readouterr().err


def test_not_achieved_is_still_exit_0_and_dir_argument(tmp_path, capsys):
    write(tmp_path, dict(GOOD, dat_achieved=False, max_pos_err=3.0))
    assert summary.main([str(tmp_path)]) == 0
    assert "max_pos_err=3.00e+00 max_vel_err=2.99e-02 dat_achieved=false" in capsys.readouterr().out


def test_invalid(tmp_path, capsys):
    assert summary.main([str(tmp_path / "missing.json")]) == 1
    assert "No such file" in capsys.readouterr().err
    assert summary.main([str(write(tmp_path, "{not json"))]) == 1
    assert "invalid JSON" in capsys.readouterr().err
    bad = dict(GOOD)
    del bad["rtf"]
    assert summary.main([str(write(tmp_path, bad))]) == 1
    assert "missing key(s) rtf" in capsys.readouterr().err
    assert summary.main([str(write(tmp_path, dict(GOOD, dat_achieved="yes")))]) == 1
    assert summary.main([str(write(tmp_path, dict(GOOD, max_pos_err="small")))]) == 1
    assert summary.main([str(write(tmp_path, "[1, 2]"))]) == 1


def test_console_script(tmp_path):
    p = write(tmp_path, GOOD)
    r = subprocess.run([entry_point("dat-summary"), str(p)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("result: scenario=paper-case1 ")
    r = subprocess.run([entry_point("dat-summary"), str(tmp_path / "x.json")], capture_output=True, text=True)
    assert r.returncode != 0


def test_bad_inputs_are_one_clear_line(tmp_path, capsys):
    """Every bad input: exit 1, 'dat-summary: error: FILE: what is wrong', no traceback."""
    log = tmp_path / "run" / "log.lcm"
    log.parent.mkdir()
    log.write_bytes(b"\xed\xa1\xda\x01\x00\x00\x00\x00" + bytes(range(256)))  # an lcm-logger event header
    (tmp_path / "empty").mkdir()
    latin1 = tmp_path / "latin1.json"
    latin1.write_bytes('{"scenario": "café"}'.encode("latin-1"))
    cases = [
        (log, "an LCM log, not a summary.json; expected an SIL run's summary.json or its run directory"),
        (tmp_path / "empty", "no summary.json in this directory"),
        (write(tmp_path, "", "blank.json"), "empty file"),
        (latin1, "not a summary.json: not UTF-8 text (byte 17 is 0xe9)"),
        (write(tmp_path, "[1, 2]", "array.json"), "not a JSON object (the file holds an array)"),
        (write(tmp_path, '"paper-case1"', "string.json"), "not a JSON object (the file holds a string)"),
        (write(tmp_path, "null", "null.json"), "not a JSON object (the file holds null)"),
        (write(tmp_path, "{not json", "bad.json"), "invalid JSON: Expecting property name"),
        (write(tmp_path, "[" * 100_000, "deep.json"), "invalid JSON"),
        (write(tmp_path, {"scenario": "x"}, "keys.json"), "missing key(s) max_pos_err, max_vel_err, dat_achieved, rtf"),
        (write(tmp_path, dict(GOOD, scenario=7), "scen.json"), "'scenario' must be a string, got 7"),
    ]
    for path, what in cases:
        assert summary.main([str(path)]) == 1, path
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
        assert err.startswith(f"dat-summary: error: {path}"), err
        assert what in err, (what, err)


def test_binary_file_console_script(tmp_path):
    """The reported case: dat-summary RUN/log.lcm."""
    log = tmp_path / "log.lcm"
    log.write_bytes(b"\xed\xa1\xda\x01" + b"\xff" * 64)
    r = subprocess.run([entry_point("dat-summary"), str(log)], capture_output=True, text=True)
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr == (f"dat-summary: error: {log}: an LCM log, not a summary.json; expected an SIL run's "
                        f"summary.json or its run directory (e.g. {tmp_path / 'summary.json'})\n")
    other = tmp_path / "blob.bin"
    other.write_bytes(b"\x00\xff\xfe binary")
    r = subprocess.run([entry_point("dat-summary"), str(other)], capture_output=True, text=True)
    assert r.returncode == 1 and "not UTF-8 text" in r.stderr and "Traceback" not in r.stderr


def test_utf8_bom_is_accepted(tmp_path, capsys):
    p = tmp_path / "summary.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps(GOOD).encode())
    assert summary.main([str(tmp_path)]) == 0
    assert capsys.readouterr().out.startswith("result: scenario=paper-case1 ")


def test_ill_typed_fields_are_refused_naming_the_field(tmp_path, capsys):
    """A status that is an object was ignored (the line read like a normal
    result); the optional fields the line uses must have their types."""
    cases = [("status", {"kind": "agent error"}, "'status' must be a string, got {\"kind\": \"agent error\"}"),
             ("status", None, "'status' must be a string, got null"),
             ("arith", 64, "'arith' must be a string, got 64"),
             ("steps_done", "all", "'steps_done' must be an integer or null, got \"all\""),
             ("steps", 2.5, "'steps' must be an integer or null, got 2.5"),
             ("error_window_s", [5], "'error_window_s' must be a number or null, got [5]"),
             ("error_window_done_s", True, "'error_window_done_s' must be a number or null, got true")]
    for key, val, what in cases:
        p = write(tmp_path, dict(GOOD, **{key: val}))
        assert summary.main([str(p)]) == 1, key
        out, err = capsys.readouterr()
        assert out == "" and err == f"dat-summary: error: {p}: {what}\n", err
    p = write(tmp_path, dict(GOOD, steps_done=None, error_window_s=None, error_window_done_s=None))
    assert summary.main([str(p)]) == 0  # null: what dat-sil writes for what the run did not reach
    assert "window=" not in capsys.readouterr().out


def test_nan_and_infinity_are_not_json(tmp_path, capsys):
    for lit in ("NaN", "Infinity", "-Infinity"):
        p = write(tmp_path, json.dumps(GOOD).replace('"rtf": 5.123', f'"rtf": {lit}'))
        assert lit in p.read_text()
        assert summary.main([str(p)]) == 1, lit
        out, err = capsys.readouterr()
        assert out == "" and err.startswith(f"dat-summary: error: {p}: invalid JSON: 'rtf': {lit} is not JSON"), err


def test_a_number_past_the_double_range_is_refused_naming_its_key(tmp_path, capsys):
    """1e999 is JSON text, but no double: json.loads made it inf, and dat-summary printed
    max_pos_err=inf (a 400-digit integer was a traceback, float() of it an OverflowError),
    though Infinity itself is refused.  Now it is refused like Infinity, naming the key."""
    big = "1" + "0" * 400
    for key, lit, shown in (("max_pos_err", "1e999", "1e999"), ("rtf", "-1e400", "-1e400"),
                            ("max_vel_err", big, "100000000000... (401 characters)"),
                            ("error_window_s", "2e308", "2e308")):
        p = write(tmp_path, json.dumps(dict(GOOD, **{key: 0.5})).replace(f'"{key}": 0.5', f'"{key}": {lit}'))
        assert lit in p.read_text()
        assert summary.main([str(p)]) == 1, key
        out, err = capsys.readouterr()
        assert out == "" and err == (f"dat-summary: error: {p}: invalid JSON: '{key}': {shown} is beyond the double "
                                     "range (about 1.8e308 in magnitude) (dat-sil writes null for a number that is not "
                                     "finite); expected an SIL run's summary.json or its run directory\n"), err
    p = write(tmp_path, json.dumps(dict(GOOD, max_pos_err=1.7e308, max_sum_drift=1e-999)))  # in range: a line
    assert summary.main([str(p)]) == 0
    assert "max_pos_err=1.70e+308" in capsys.readouterr().out


def test_control_characters_are_escaped_and_numbers_short(tmp_path, capsys):
    """A newline in scenario split the one line; rtf 1e308 printed 309 digits."""
    p = write(tmp_path, dict(GOOD, scenario="case\nresult: scenario=fake\x1b[2J", arith="dou\tble"))
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1, out
    assert out.startswith('result: scenario="case\\nresult: scenario=fake\\x1b[2J" arith="dou\\tble" '), out
    p = write(tmp_path, dict(GOOD, rtf=1e308, status="agent died", error_window_s=1e300, error_window_done_s=3.0,
                             steps_done=1, steps=2))
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert out.endswith(" window=3.00/1e+300s dat_achieved=true rtf=1e+308\n"), out
    p = write(tmp_path, dict(GOOD, rtf=123456.78))
    assert summary.main([str(p)]) == 0
    assert capsys.readouterr().out.endswith(" rtf=123456.8\n")  # below 1e6: as before


def test_stdout_that_cannot_be_written(tmp_path):
    """stdout on a full disk (a file size limit here: EFBIG) was a traceback."""
    import resource
    import sys

    p = write(tmp_path, GOOD)
    with open(tmp_path / "out.txt", "wb") as out:
        r = subprocess.run([sys.executable, "-B", "-m", "dat_tools.summary", str(tmp_path)], stdout=out,
                           stderr=subprocess.PIPE, text=True,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)))
    assert r.returncode == 1 and r.stderr == "dat-summary: error: cannot write stdout: [Errno 27] File too large\n", \
        r.stderr
    assert p.exists()


def test_a_null_steps_or_steps_done_with_a_window_is_no_window_not_a_traceback(tmp_path, capsys):
    """steps and steps_done may be null (what a run did not reach) while the window's numbers are
    there: the line then has no window= (nothing to compare), not a TypeError of None < int."""
    for nulls in ({"steps_done": None}, {"steps": None}, {"steps": None, "steps_done": None}):
        d = dict(GOOD, status="agent died", error_window_s=5.0, error_window_done_s=3.0, steps_done=18000)
        p = write(tmp_path, dict(d, **nulls))
        assert summary.main([str(p)]) == 0, nulls
        out = capsys.readouterr().out
        assert out.startswith('result: scenario=paper-case1 status="agent died" max_pos_err=4.82e-04 ') and \
            "window=" not in out, (nulls, out)


# ---------------------------------------------------------------- from a hand mutation audit
def test_the_largest_double_is_in_range_and_a_24_character_number_is_shown_whole(tmp_path, capsys):
    """1.7976931348623157e+308 (the largest double) is a number, not 'beyond the double range';
    a number past the range is named as written up to 24 characters, shortened from 25 on."""
    import sys

    p = write(tmp_path, dict(GOOD, max_pos_err=sys.float_info.max))
    assert "1.7976931348623157e+308" in p.read_text()
    assert summary.main([str(p)]) == 0
    assert "max_pos_err=1.80e+308 " in capsys.readouterr().out
    for lit, shown in (("1.00000000000000000e+999", "1.00000000000000000e+999"),
                       ("1.000000000000000000e+999", "1.0000000000... (25 characters)")):
        p = write(tmp_path, json.dumps(GOOD).replace('"rtf": 5.123', f'"rtf": {lit}'))
        assert summary.main([str(p)]) == 1, lit
        assert f"invalid JSON: 'rtf': {shown} is beyond the double range" in capsys.readouterr().err, lit


def test_numbers_from_1e6_on_are_in_g_style_with_two_more_digits(tmp_path, capsys):
    """The module doc: magnitudes of 1e6 or more in %g style: rtf 1e6 is 1e+06 (not 1000000.0),
    with the decimals' number of significant digits plus 2 (rtf 1.23e+06, window 2.346e+06)."""
    for rtf, shown in ((1e6, "1e+06"), (999999.9, "999999.9"), (1234567.0, "1.23e+06"), (-1234567.0, "-1.23e+06")):
        assert summary.main([str(write(tmp_path, dict(GOOD, rtf=rtf)))]) == 0
        assert capsys.readouterr().out.endswith(f" rtf={shown}\n"), rtf
    p = write(tmp_path, dict(GOOD, error_window_s=2345678.0, error_window_done_s=1e6, steps_done=1, steps=2))
    assert summary.main([str(p)]) == 0
    assert " window=1e+06/2.346e+06s " in capsys.readouterr().out


def test_a_summary_from_a_named_pipe_is_read(tmp_path, capsys):
    """The module doc: a named pipe is read (a shell's <(...)), unlike a device."""
    import os
    import threading

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)

    def feed():
        with open(fifo, "w") as f:
            f.write(json.dumps(GOOD))

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    try:
        assert summary.main([str(fifo)]) == 0
    finally:
        if t.is_alive():  # the reader never opened it: unblock the writer
            os.close(os.open(fifo, os.O_RDONLY | os.O_NONBLOCK))
        t.join(5)
    assert capsys.readouterr().out == ("result: scenario=paper-case1 max_pos_err=4.82e-04 max_vel_err=2.99e-02 "
                                       "dat_achieved=true rtf=5.1\n")


def test_escapes_of_quotes_backslashes_and_characters_past_the_bmp(tmp_path, capsys):
    """A scenario shown quoted (it has a control character) has its quotes and backslashes
    escaped too (the quoted value ends at its closing quote), a carriage return is \\r, and a
    character that is not printable is \\xHH below 0x100, \\uHHHH below 0x10000, \\UHHHHHHHH
    from there."""
    p = write(tmp_path, dict(GOOD, scenario='say "hi"\\now\n\r\x07\u2028\U000e0001'))
    assert summary.main([str(p)]) == 0
    out = capsys.readouterr().out
    assert out.startswith('result: scenario="say \\"hi\\"\\\\now\\n\\r\\x07\\u2028\\U000e0001" max_pos_err='), out


def test_ill_typed_documents_and_fields_are_named_by_their_json_kind(tmp_path, capsys):
    """A file holding true is 'a boolean' (not 'a number', bool being an int in Python), 3.5 and
    7 'a number'; whitespace only is an empty file; a boolean steps_done is not an integer."""
    for text, what in (("true", "not a JSON object (the file holds a boolean)"),
                       ("3.5", "not a JSON object (the file holds a number)"),
                       ("7", "not a JSON object (the file holds a number)"),
                       (" \n\t\n", "empty file"),
                       (json.dumps(dict(GOOD, steps_done=True)), "'steps_done' must be an integer or null, got true"),
                       (json.dumps(dict(GOOD, saturations=False)), "'saturations' must be an integer or null, got false")):
        p = write(tmp_path, text)
        assert summary.main([str(p)]) == 1, text
        out, err = capsys.readouterr()
        assert out == "" and err.startswith(f"dat-summary: error: {p}: {what}"), (text, err)
