"""dat-summary: one line of an SIL run's summary.json.

    dat-summary SUMMARY.json|RUN_DIR

prints, e.g.

    result: scenario=paper-case1 arith=double max_pos_err=4.82e-04 max_vel_err=2.99e-02 dat_achieved=true rtf=5.1

arith is left out for a summary without it. A run that did not complete says
so: status="agent error" (its "status") and, when it stopped before its final
error window, max_pos_err=n/a max_vel_err=n/a (summary.json has null there);
when it stopped inside the window, window=2.00/5.00s after the errors (the part
of the error window they are over: error_window_done_s / error_window_s);
rtf=n/a when dat-sil wrote the summary because the plant wrote none;
saturations=N after the errors when the fixed-point build clamped N values
(summary.json "saturations" > 0: the figures are then not the unclamped
algorithm's); inputs=continuous after arith when the scenario's input model
is not the default held one (README, "Finding: sampled a^r").

It is a report: the exit status is 0 whether or not DAT was achieved; it is 1,
with one line saying what is wrong, if the file is missing (or the directory
has no summary.json), is not a regular file (a device such as /dev/null; a
named pipe is read), is not UTF-8 text (e.g. the run's log.lcm), is not JSON,
is not a JSON object, or lacks (or has ill-typed) keys scenario, max_pos_err,
max_vel_err, dat_achieved, rtf, or has an ill-typed arith, status or inputs
(strings), error_window_s, error_window_done_s (numbers), steps,
steps_done or saturations (integers; these five may be null); NaN and Infinity, which are not JSON, are refused,
and so is a number past the double range (1e999), naming its key.
A scenario or arith with control characters (a newline) is shown quoted with
them escaped; numbers of magnitude 1e6 or more are shown in %g style.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ._common import JSONNumberError, ToolError, loads_json, not_regular, parser, run_main

REQUIRED = ("scenario", "max_pos_err", "max_vel_err", "dat_achieved", "rtf")
EXPECTED = "expected an SIL run's summary.json or its run directory"
LCM_LOG_MAGIC = b"\xed\xa1\xda\x01"  # the first bytes of every lcm-logger event


def _num(d, key, path, nullable=False):
    v = d[key]
    if v is None and nullable:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ToolError(f"{path}: '{key}' must be a number, got {json.dumps(v)}")
    return float(v)


def _e(x):
    if x is None:
        return "n/a"  # null: the run stopped before its error window (or diverged)
    return f"{x:.2e}" if math.isfinite(x) else str(x)


def _f(x, digits):
    """x with `digits` decimals, or in %g style (not 309 digits) from 1e6 in magnitude on."""
    return f"{x:.{digits}f}" if abs(x) < 1e6 else f"{x:.{digits + 2}g}"


def _text(s):
    """A string field as written in the line: as it is if printable, else
    quoted with its control characters escaped (a newline in it split the
    one line)."""
    if s.isprintable():
        return s
    esc = {"\n": "\\n", "\r": "\\r", "\t": "\\t", '"': '\\"', "\\": "\\\\"}
    out = []
    for c in s:
        if c in esc:
            out.append(esc[c])
        elif c.isprintable() or c == " ":
            out.append(c)
        else:
            out.append(f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}" if ord(c) < 0x10000
                       else f"\\U{ord(c):08x}")
    return '"' + "".join(out) + '"'


# optional keys: what each must be when present (null allowed for the numbers: dat-sil writes null
# for what a run did not reach)
_OPTIONAL = {"arith": "string", "status": "string", "inputs": "string", "error_window_done_s": "number", "error_window_s": "number",
             "steps": "integer", "steps_done": "integer", "saturations": "integer"}


def _check_optional(d, path):
    for key, kind in _OPTIONAL.items():
        if key not in d:
            continue
        v = d[key]
        if kind == "string":
            ok = isinstance(v, str)
        elif v is None:
            ok = True
        elif kind == "number":
            ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        else:
            ok = isinstance(v, int) and not isinstance(v, bool)
        if not ok:
            what = {"string": "a string", "number": "a number or null", "integer": "an integer or null"}[kind]
            raise ToolError(f"{path}: '{key}' must be {what}, got {json.dumps(v)}")


def _json_kind(v):
    for t, name in ((bool, "a boolean"), (str, "a string"), (int, "a number"), (float, "a number"),
                    (list, "an array")):
        if isinstance(v, t):
            return name
    return "null" if v is None else type(v).__name__


def summary_line(d: dict, path="summary.json") -> str:
    if not isinstance(d, dict):
        raise ToolError(f"{path}: not a JSON object (the file holds {_json_kind(d)}); {EXPECTED}")
    missing = [k for k in REQUIRED if k not in d]
    if missing:
        raise ToolError(f"{path}: missing key(s) {', '.join(missing)}")
    if not isinstance(d["scenario"], str):
        raise ToolError(f"{path}: 'scenario' must be a string, got {json.dumps(d['scenario'])}")
    if not isinstance(d["dat_achieved"], bool):
        raise ToolError(f"{path}: 'dat_achieved' must be true or false, got {json.dumps(d['dat_achieved'])}")
    pe, ve = (_num(d, k, path, nullable=True) for k in ("max_pos_err", "max_vel_err"))
    rtf = _num(d, "rtf", path, nullable=True)  # null: the launcher wrote the summary (the plant could not)
    _check_optional(d, path)
    arith = f" arith={_text(d['arith'])}" if "arith" in d else ""
    # the input model when it is not the default: the errors are against a^r integrated in continuous time
    if d.get("inputs", "held") != "held":
        arith += f" inputs={_text(d['inputs'])}"
    status = d.get("status")
    failed = f" status={json.dumps(status)}" if isinstance(status, str) and status != "ok" else ""
    done, window = d.get("error_window_done_s"), d.get("error_window_s")
    steps, steps_done = d.get("steps"), d.get("steps_done")
    partial = ""
    nums = (done, window, steps, steps_done)
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in nums) and steps_done < steps:
        # stopped inside its window: the errors are over a part of it only (a run that
        # completed covered its whole window, even one error_window / dt rounds)
        partial = f" window={_f(done, 2)}/{_f(window, 2)}s"
    sat = d.get("saturations")
    if isinstance(sat, int) and sat > 0:
        # fixed point clamped a value: the figures are not those of the unclamped algorithm (a clamp of u
        # breaks Algorithm 1's sum property for the rest of the run), so it is on the line
        partial += f" saturations={sat}"
    return (f"result: scenario={_text(d['scenario'])}{arith}{failed} max_pos_err={_e(pe)} max_vel_err={_e(ve)}"
            f"{partial} dat_achieved={'true' if d['dat_achieved'] else 'false'} "
            f"rtf={'n/a' if rtf is None else _f(rtf, 1)}")


def _main(argv):
    ap = parser("dat-summary", __doc__)
    ap.add_argument("summary", help="summary.json of an SIL run, or the run directory")
    a = ap.parse_args(argv)
    p, d = read_summary(a.summary)
    print(summary_line(d, p))
    return 0


def read_summary(path):
    """(file, its JSON value) for summary.json `path` (or `path`/summary.json
    for a directory); ToolError, saying what is wrong, for anything unreadable."""
    p = Path(path)
    if p.is_dir():
        if not (p / "summary.json").exists():
            raise ToolError(f"{p}: no summary.json in this directory; {EXPECTED}")
        p = p / "summary.json"
    why = not_regular(p, allow_pipe=True)
    if why:  # /dev/null read as an "empty file", /dev/zero without end
        raise ToolError(f"{p}: {why}; {EXPECTED}")
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ToolError(f"{p}: {e.strerror or e}; {EXPECTED}") from e
    if data.startswith(LCM_LOG_MAGIC):
        raise ToolError(f"{p}: an LCM log, not a summary.json; {EXPECTED} "
                        f"(e.g. {p.parent / 'summary.json'})")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ToolError(f"{p}: not a summary.json: not UTF-8 text (byte {e.start} is "
                        f"0x{data[e.start]:02x}); {EXPECTED}") from e
    if not text.strip():
        raise ToolError(f"{p}: empty file; {EXPECTED}")
    try:
        # NaN, Infinity, -Infinity (Python's json takes them, JSON has none) and a number past
        # the double range (1e999: json.loads makes it inf, printed as max_pos_err=inf) are refused
        return p, loads_json(text)
    except JSONNumberError as e:
        raise ToolError(f"{p}: invalid JSON: {e} (dat-sil writes null for a number that is not finite); "
                        f"{EXPECTED}") from e
    except ValueError as e:  # json.JSONDecodeError
        raise ToolError(f"{p}: invalid JSON: {e}; {EXPECTED}") from e
    except RecursionError as e:
        raise ToolError(f"{p}: invalid JSON: nested too deeply; {EXPECTED}") from e


def main(argv=None):
    return run_main("dat-summary", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
