"""dat-summary: one line of an SIL run's summary.json.

    dat-summary SUMMARY.json|RUN_DIR

prints, e.g.

    result: scenario=paper-case1 arith=double max_pos_err=4.82e-04 max_vel_err=2.99e-02 dat_achieved=true rtf=5.1

arith is left out for a summary without it. A run that did not complete says
so: status="agent error" (its "status") and, when it stopped before its final
error window, max_pos_err=n/a max_vel_err=n/a (summary.json has null there).

It is a report: the exit status is 0 whether or not DAT was achieved; it is 1
if the file is missing, not JSON, or lacks (or has ill-typed) keys scenario,
max_pos_err, max_vel_err, dat_achieved, rtf.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ._common import ToolError, run_main

REQUIRED = ("scenario", "max_pos_err", "max_vel_err", "dat_achieved", "rtf")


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


def summary_line(d: dict, path="summary.json") -> str:
    if not isinstance(d, dict):
        raise ToolError(f"{path}: not a JSON object")
    missing = [k for k in REQUIRED if k not in d]
    if missing:
        raise ToolError(f"{path}: missing key(s) {', '.join(missing)}")
    if not isinstance(d["scenario"], str):
        raise ToolError(f"{path}: 'scenario' must be a string")
    if not isinstance(d["dat_achieved"], bool):
        raise ToolError(f"{path}: 'dat_achieved' must be true or false, got {json.dumps(d['dat_achieved'])}")
    pe, ve = (_num(d, k, path, nullable=True) for k in ("max_pos_err", "max_vel_err"))
    rtf = _num(d, "rtf", path)
    arith = f" arith={d['arith']}" if isinstance(d.get("arith"), str) else ""
    status = d.get("status")
    failed = f" status={json.dumps(status)}" if isinstance(status, str) and status != "ok" else ""
    return (f"result: scenario={d['scenario']}{arith}{failed} max_pos_err={_e(pe)} max_vel_err={_e(ve)} "
            f"dat_achieved={'true' if d['dat_achieved'] else 'false'} rtf={rtf:.1f}")


def _main(argv):
    ap = argparse.ArgumentParser(prog="dat-summary", description=__doc__.split("\n\n")[0])
    ap.add_argument("summary", help="summary.json of an SIL run, or the run directory")
    a = ap.parse_args(argv)
    p = Path(a.summary)
    if p.is_dir():
        p = p / "summary.json"
    try:
        text = p.read_text()
    except OSError as e:
        raise ToolError(f"{p}: {e.strerror or e}") from e
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise ToolError(f"{p}: invalid JSON: {e}") from e
    print(summary_line(d, p))
    return 0


def main(argv=None):
    return run_main("dat-summary", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
