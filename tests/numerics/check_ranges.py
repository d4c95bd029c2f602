#!/usr/bin/env python3
"""check_ranges.py - the documented ranges of docs/fixed-point.md against what
the paper scenarios actually reach (issue 3, acceptance 3).

    check_ranges.py DOC.md RESULT.json...          check; exit 1 on any violation
    check_ranges.py --table RESULT.json...         print the measured maxima as a
                                                   markdown table and a JSON ranges block

DOC.md holds one ```json block (the "Documented ranges" section) with
"headroom" and, per scenario, quantity -> documented max |value|.  RESULT.json
are outputs of tests/numerics/dat_numerics.c (one per scenario and
arithmetic).  For every result, every quantity it recorded must be documented
for its scenario, and

    measured max  <=  documented  <=  measured max * (1 + headroom)

i.e. the range is never exceeded and the document is not loose (the stated
headroom is really the margin).  Also: documented <= max_representable (the
format holds it; for the quantities listed in "relpos_quantities", which have
the relative positions' own format, relpos_max_representable), and 0
fixed-point saturations.
"""
import json
import math
import re
import sys


def doc_ranges(path):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    blocks = re.findall(r"```json\s*\n(.*?)\n```", text, re.S)
    if len(blocks) != 1:
        raise SystemExit(f"{path}: expected exactly one ```json block, found {len(blocks)}")
    try:
        doc = json.loads(blocks[0])
    except json.JSONDecodeError as e:
        raise SystemExit(f"{path}: the json block does not parse: {e}")
    for key in ("headroom", "max_representable", "scenarios"):
        if key not in doc:
            raise SystemExit(f"{path}: the json block has no '{key}'")
    return doc


def load_result(path):
    try:
        with open(path, encoding="utf-8") as f:
            r = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SystemExit(f"{path}: {e}")
    for key in ("scenario", "arith", "max", "saturations"):
        if key not in r:
            raise SystemExit(f"{path}: no '{key}' (not a dat-numerics result?)")
    return r


def check(doc_path, result_paths):
    doc = doc_ranges(doc_path)
    headroom = float(doc["headroom"])
    maxrep = float(doc["max_representable"])
    # quantities stored in another format than dat_real_t's: their own bound
    own = {q: float(doc["relpos_max_representable"]) for q in doc.get("relpos_quantities", [])}
    problems = []
    checked = 0
    for rp in result_paths:
        r = load_result(rp)
        scn, arith = r["scenario"], r["arith"]
        where = f"{scn} ({arith})"
        ranges = doc["scenarios"].get(scn)
        if ranges is None:
            problems.append(f"{where}: scenario not documented in {doc_path}")
            continue
        if arith == "fixed" and r["saturations"] != 0:
            problems.append(f"{where}: {r['saturations']} fixed-point saturations (documented: 0)")
        for q, measured in r["max"].items():
            if not math.isfinite(measured):
                problems.append(f"{where}: {q}: non-finite maximum")
                continue
            if q not in ranges:
                problems.append(f"{where}: {q} (max {measured:.6g}) is not documented")
                continue
            d = float(ranges[q])
            checked += 1
            if measured > d:
                problems.append(f"{where}: {q}: measured max {measured:.6g} exceeds the documented {d:.6g}")
            elif d > measured * (1.0 + headroom):
                problems.append(
                    f"{where}: {q}: documented {d:.6g} is looser than measured {measured:.6g} "
                    f"+ {100 * headroom:g} % headroom ({measured * (1 + headroom):.6g}): the doc is stale")
            if d > own.get(q, maxrep):
                problems.append(f"{where}: {q}: documented {d:.6g} is beyond the format ({own.get(q, maxrep):.6g})")
        for q in ranges:
            if q not in r["max"]:
                problems.append(f"{where}: documented {q} was not measured (stale entry?)")
    for p in problems:
        print("check_ranges: " + p)
    if problems:
        print(f"check_ranges: FAILED ({len(problems)} problem(s))")
        return 1
    print(f"check_ranges: {checked} maxima of {len(result_paths)} runs within the documented ranges "
          f"(headroom {100 * headroom:g} %, 0 saturations)")
    return 0


def round_up(v):
    """v rounded up to 3 significant digits (never below v), for the doc."""
    if v == 0:
        return 0.0
    step = 10.0 ** (math.floor(math.log10(abs(v))) - 2)
    u = float(f"{math.ceil(v / step) * step:.4g}")
    while u < v:
        u = float(f"{u + step:.4g}")
    return u


def table(result_paths):
    res = [load_result(p) for p in result_paths]
    scns = sorted({r["scenario"] for r in res})
    ariths = ["double", "float", "fixed"]
    by = {(r["scenario"], r["arith"]): r for r in res}
    names = []
    for r in res:
        for q in r["max"]:
            if q not in names:
                names.append(q)
    hdr = "| quantity |" + "".join(f" {s} {a} |" for s in scns for a in ariths if (s, a) in by)
    print(hdr)
    print("|---|" + "---|" * (hdr.count("|") - 2))
    for q in names:
        row = f"| `{q}` |"
        for s in scns:
            for a in ariths:
                if (s, a) in by:
                    m = by[(s, a)]["max"].get(q)
                    t = by[(s, a)].get("max_tail", {}).get(q)
                    row += " - |" if m is None else f" {m:.4g} ({t:.3g}) |"
        print(row)
    print()
    out = {}
    for s in scns:
        out[s] = {}
        for q in names:
            vals = [by[(s, a)]["max"][q] for a in ariths if (s, a) in by and q in by[(s, a)]["max"]]
            if vals:
                out[s][q] = round_up(max(vals))
    print(json.dumps(out, indent=2))
    return 0


def main(argv):
    if len(argv) >= 2 and argv[0] == "--table":
        return table(argv[1:])
    if len(argv) < 2:
        print(__doc__)
        return 2
    return check(argv[0], argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
