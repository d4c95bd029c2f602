#!/usr/bin/env python3
"""check_ranges.py - docs/fixed-point.md against the code and against what the
paper scenarios actually reach (issue 3, acceptance 3).

    check_ranges.py DOC.md RESULT.json...          check; exit 1 on any violation
    check_ranges.py --table RESULT.json...         print the measured maxima as a
                                                   markdown table and a JSON ranges block

RESULT.json are outputs of tests/numerics/dat_numerics.c (one per scenario and
arithmetic); at least one must be of the fixed build, whose "fixed_format"
(the fraction bits, LSB and largest value of dat_real_t, dat_dt_t and
dat_relpos_t, from dat_fixed.h's macros) the document is checked against.

DOC.md holds one ```json block (the "Documented ranges" section) and the
ranges table of "How the format was chosen".  Checked:

  formats   the block's format, fraction_bits, lsb, max_representable,
            dt_format, relpos_format and relpos_max_representable equal the
            fixed build's, and the document's first paragraph names the same
            formats (**Q16.15**, "15 fraction bits", 2^-15, **Q0.31**,
            **Q11.20**);
  block     per scenario, every quantity a result recorded ("max", and
            "unconverted_max" under "unconverted": the plant's x, v, r, v^r
            where the algorithm does not read them) is documented, and
                measured max  <=  documented  <=  measured max * (1 + headroom)
            (the range is never exceeded and not loose); no documented
            quantity unmeasured; documented <= the format's largest value
            (relpos_max_representable for "relpos_quantities"); 0 fixed-point
            saturations;
  table     every row names its quantities in backticks, every documented
            quantity has a row, and each scenario column's cell ("A (B)",
            "A, A2 (B, B2)", "-" for none, "not converted: plant A (B)") equals
            the fixed build's maximum (A) and maximum over t >= tail (B)
            rounded to the digits shown (half a unit of the last digit), and
            the float and double builds' within one unit; the integer-bits
            column (its leading number) is the fewest integer bits holding the
            block's largest documented range of the row's quantities.
"""
import json
import math
import re
import sys


def read_doc(path):
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise SystemExit(f"{path}: {e}")
    blocks = re.findall(r"```json\s*\n(.*?)\n```", text, re.S)
    if len(blocks) != 1:
        raise SystemExit(f"{path}: expected exactly one ```json block, found {len(blocks)}")
    try:
        doc = json.loads(blocks[0])
    except json.JSONDecodeError as e:
        raise SystemExit(f"{path}: the json block does not parse: {e}")
    for key in ("format", "fraction_bits", "lsb", "max_representable", "dt_format", "relpos_format",
                "relpos_max_representable", "headroom", "scenarios"):
        if key not in doc:
            raise SystemExit(f"{path}: the json block has no '{key}'")
    return text, doc


def load_result(path):
    try:
        with open(path, encoding="utf-8") as f:
            r = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SystemExit(f"{path}: {e}")
    for key in ("scenario", "arith", "max", "max_tail", "saturations", "fixed_format"):
        if key not in r:
            raise SystemExit(f"{path}: no '{key}' (not a result of this dat-numerics?)")
    r.setdefault("unconverted_max", {})
    r.setdefault("unconverted_max_tail", {})
    r["path"] = path
    return r


def qformat(frac):
    return f"Q{31 - frac}.{frac}"


def check_formats(doc_path, text, doc, results, problems):
    fixed = [r for r in results if r["arith"] == "fixed"]
    if not fixed:
        problems.append("no result of the fixed build: the document's formats were not checked")
        return
    intro = text.split("\n## ", 1)[0]
    for r in fixed:
        f = r["fixed_format"]
        if not isinstance(f, dict):
            problems.append(f"{r['path']}: a fixed-build result without its formats (fixed_format)")
            continue
        want = {
            "format": qformat(f["fraction_bits"]),
            "fraction_bits": f["fraction_bits"],
            "lsb": f["lsb"],
            "max_representable": f["max_representable"],
            "dt_format": qformat(f["dt_fraction_bits"]),
            "relpos_format": qformat(f["relpos_fraction_bits"]),
            "relpos_max_representable": f["relpos_max_representable"],
        }
        for key, v in want.items():
            if doc[key] != v:
                problems.append(f"{doc_path}: json block: {key} is {doc[key]!r}, the fixed build's "
                                f"({r['path']}) is {v!r}")
        fb = f["fraction_bits"]
        for s in (f"**{want['format']}**", f"{fb} fraction bits", f"2^-{fb}", f"**{want['dt_format']}**",
                  f"**{want['relpos_format']}**"):
            if s not in intro:
                problems.append(f"{doc_path}: the first paragraph does not say '{s}' (the fixed build's "
                                f"formats, {r['path']})")


def check_block(doc_path, doc, results, problems):
    headroom = float(doc["headroom"])
    maxrep = float(doc["max_representable"])
    own = {q: float(doc["relpos_max_representable"]) for q in doc.get("relpos_quantities", [])}
    checked = 0
    for r in results:
        scn, arith = r["scenario"], r["arith"]
        where = f"{scn} ({arith})"
        ranges = doc["scenarios"].get(scn)
        if ranges is None:
            problems.append(f"{where}: scenario not documented in {doc_path}")
            continue
        if arith == "fixed" and r["saturations"] != 0:
            problems.append(f"{where}: {r['saturations']} fixed-point saturations (documented: 0)")
        stored = {q: v for q, v in ranges.items() if q != "unconverted"}
        for label, doc_r, meas, bound in (("", stored, r["max"], True),
                                          ("unconverted ", ranges.get("unconverted", {}), r["unconverted_max"],
                                           False)):
            for q, measured in meas.items():
                if not math.isfinite(measured):
                    problems.append(f"{where}: {label}{q}: non-finite maximum")
                    continue
                if q not in doc_r:
                    problems.append(f"{where}: {label}{q} (max {measured:.6g}) is not documented")
                    continue
                d = float(doc_r[q])
                checked += 1
                if measured > d:
                    problems.append(f"{where}: {label}{q}: measured max {measured:.6g} exceeds the documented {d:.6g}")
                elif d > measured * (1.0 + headroom):
                    problems.append(
                        f"{where}: {label}{q}: documented {d:.6g} is looser than measured {measured:.6g} "
                        f"+ {100 * headroom:g} % headroom ({measured * (1 + headroom):.6g}): the doc is stale")
                if bound and d > own.get(q, maxrep):
                    problems.append(f"{where}: {q}: documented {d:.6g} is beyond the format ({own.get(q, maxrep):.6g})")
            for q in doc_r:
                if q not in meas:
                    problems.append(f"{where}: documented {label}{q} was not measured (stale entry?)")
    return checked


NUM = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"


def parse_numbers(s):
    """'1.80, 4.00' -> [(1.8, 0.01), (4.0, 0.01)]: value and the unit of its last digit."""
    out = []
    for tok in [t.strip() for t in s.split(",")]:
        if not re.fullmatch(NUM, tok):
            return None
        mant = tok.split("e")[0]
        unit = 10.0 ** -(len(mant.split(".")[1]) if "." in mant else 0)
        if "e" in tok:
            unit *= 10.0 ** int(tok.split("e")[1])
        out.append((float(tok), unit))
    return out


def parse_cell(cell):
    """-> ('none',) | (kind, values, tails) with kind 'stored' or 'unconverted', or None."""
    c = cell.replace("**", "").strip()
    if c == "-":
        return ("none",)
    kind = "stored"
    m = re.fullmatch(r"not converted: plant (.*)", c)
    if m:
        kind, c = "unconverted", m.group(1)
    m = re.fullmatch(r"([^()]+?)\s*\(([^()]+)\)", c)
    if not m:
        return None
    vals, tails = parse_numbers(m.group(1)), parse_numbers(m.group(2))
    if vals is None or tails is None or len(vals) != len(tails):
        return None
    return (kind, vals, tails)


def int_bits(v):
    """The fewest integer bits b >= 0 with |v| < 2^b."""
    b = 0
    while abs(v) >= 2.0 ** b:
        b += 1
    return b


def check_table(doc_path, text, doc, results, problems):
    lines = text.splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith("| quantity (name in the check) |"))
    except StopIteration:
        problems.append(f"{doc_path}: no ranges table ('| quantity (name in the check) | ...')")
        return 0
    header = [c.strip() for c in lines[start].strip().strip("|").split("|")]
    scn_cols = []
    for c in header[1:-1]:
        m = re.search(r"`([\w.-]+)`", c)
        if not m:
            problems.append(f"{doc_path}:{start + 1}: table column '{c}' names no scenario in backticks")
            return 0
        scn_cols.append(m.group(1))
    by = {(r["scenario"], r["arith"]): r for r in results}
    named = set()
    cells = 0
    for ln in range(start + 2, len(lines)):
        line = lines[ln]
        if not line.startswith("|"):
            break
        where = f"{doc_path}:{ln + 1}"
        row = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(row) != len(header):
            problems.append(f"{where}: {len(row)} cells, the header has {len(header)}")
            continue
        names = re.findall(r"`([a-z_]+)`", row[0])
        if not names:
            problems.append(f"{where}: the row names no quantity in backticks: {row[0]!r}")
            continue
        named.update(names)
        for scn, cell in zip(scn_cols, row[1:-1]):
            parsed = parse_cell(cell)
            if parsed is None:
                problems.append(f"{where}: {scn}: cannot read the cell {cell!r} (want 'A (B)', 'A, A2 (B, B2)', "
                                f"'-' or 'not converted: plant A (B)')")
                continue
            fixed = by.get((scn, "fixed"))
            if fixed is None:
                problems.append(f"{where}: {scn}: no fixed-build result to check the row against")
                continue
            if parsed[0] == "none":
                there = [q for q in names if q in fixed["max"] or q in fixed["unconverted_max"]]
                if there:
                    problems.append(f"{where}: {scn}: the cell says '-' but {', '.join(there)} was measured")
                continue
            kind, vals, tails = parsed
            sect = "max" if kind == "stored" else "unconverted_max"
            present = [q for q in names if q in fixed[sect]]
            if not present:
                problems.append(f"{where}: {scn}: none of {', '.join(names)} is measured as "
                                f"{'stored' if kind == 'stored' else 'not converted'}")
                continue
            if len(vals) != 1 and len(vals) != len(present):
                problems.append(f"{where}: {scn}: {len(vals)} values for {len(present)} quantities ({', '.join(present)})")
                continue
            groups = [present] if len(vals) == 1 else [[q] for q in present]
            for arith in ("fixed", "float", "double"):
                r = by.get((scn, arith))
                if r is None:
                    continue
                slack = 0.5 if arith == "fixed" else 1.0
                for g, (v, vu), (t, tu) in zip(groups, vals, tails):
                    tail = f"max over t >= {r['tail_from_s']:g} s"
                    for label, sec, shown, unit in (("max", sect, v, vu), (tail, sect + "_tail", t, tu)):
                        m = max(r[sec][q] for q in g)
                        cells += 1
                        if abs(m - shown) > slack * unit * (1 + 1e-9):
                            problems.append(
                                f"{where}: {scn}: {'/'.join(g)}: the table says {label} {shown:g}, the {arith} "
                                f"build measured {m:.6g} (allowed: {slack:g} unit of the last digit shown)")
        # integer bits: from the block's documented (stored) ranges, over all scenarios
        bits = re.match(r"\s*(\d+)", row[-1].replace("**", ""))
        docd = [float(rs[q]) for rs in doc["scenarios"].values() for q in names if q in rs and q != "unconverted"]
        if bits is None:
            problems.append(f"{where}: the integer-bits cell {row[-1]!r} does not start with a number")
        elif not docd:
            problems.append(f"{where}: none of {', '.join(names)} has a documented stored range in the json block")
        elif int(bits.group(1)) != int_bits(max(docd)):
            problems.append(f"{where}: {', '.join(names)}: the table says {bits.group(1)} integer bits, "
                            f"the documented range {max(docd):g} needs {int_bits(max(docd))}")
    documented = set()
    for rs in doc["scenarios"].values():
        documented.update(q for q in rs if q != "unconverted")
        documented.update(rs.get("unconverted", {}))
    for q in sorted(documented - named):
        problems.append(f"{doc_path}: {q} is in the json block but has no row in the ranges table")
    for q in sorted(named - documented):
        problems.append(f"{doc_path}: the ranges table names {q}, which the json block does not document")
    return cells


MEASURED_ROWS = (("double", "double"), ("float", "float"),
                 ("fixed Q16.15, dt Q0.31 (`dt_fine` set), relative positions Q11.20", "fixed"))


def check_measured(doc_path, text, results, problems):
    """The "Measured" section's case-1 table: the double, float and fixed (dt_fine set)
    rows' max_pos_err, max_vel_err (each as shown, within half a unit of its last digit;
    a "(R x float)" ratio within half a unit of its last digit too) and saturations
    against the paper-case1 results.  The row of the fixed build without dt_fine is not
    made by make test-numerics and is left.  Returns the number of figures checked."""
    m = re.search(r"^## Measured.*?\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    if not m:
        problems.append(f"{doc_path}: no '## Measured' section")
        return 0
    rows = {}
    for line in m.group(1).splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 4:
            rows[cells[0]] = cells[1:]
    by = {r["arith"]: r for r in results if r["scenario"] == "paper-case1" and not r.get("eps")}
    figures = 0
    for label, arith in MEASURED_ROWS:
        where = f"{doc_path}: Measured, row '{label}'"
        row, r = rows.get(label), by.get(arith)
        if row is None:
            problems.append(f"{where}: missing")
            continue
        if r is None:
            problems.append(f"{where}: no paper-case1 result of the {arith} build to check it against")
            continue
        for cell, key in zip(row[:2], ("max_pos_err", "max_vel_err")):
            mm = re.fullmatch(r"(\S+)(?: \((\S+)x float\))?", cell)
            nums = parse_numbers(mm.group(1)) if mm else None
            if not nums or len(nums) != 1:
                problems.append(f"{where}: {key} cell {cell!r} is not a number")
                continue
            (v, unit), = nums
            figures += 1
            if abs(r[key] - v) > 0.5 * unit * (1 + 1e-9):
                problems.append(f"{where}: {key} {v:g}, the {arith} build measured {r[key]:.6g}")
            if mm.group(2):
                fl = by.get("float")
                ratio = parse_numbers(mm.group(2))
                if fl is None or not ratio:
                    problems.append(f"{where}: {key}: cannot check the ratio {mm.group(2)}x float")
                    continue
                figures += 1
                (q, qu), = ratio
                if abs(r[key] / fl[key] - q) > 0.5 * qu * (1 + 1e-9):
                    problems.append(f"{where}: {key}: {q:g}x float, measured {r[key] / fl[key]:.4g}x")
        figures += 1
        if row[2] != str(r["saturations"]):
            problems.append(f"{where}: saturations {row[2]}, the {arith} build counted {r['saturations']}")
    return figures


def check(doc_path, result_paths):
    text, doc = read_doc(doc_path)
    results = [load_result(p) for p in result_paths]
    problems = []
    check_formats(doc_path, text, doc, results, problems)
    checked = check_block(doc_path, doc, results, problems)
    cells = check_table(doc_path, text, doc, results, problems)
    measured = check_measured(doc_path, text, results, problems)
    for p in problems:
        print("check_ranges: " + p)
    if problems:
        print(f"check_ranges: FAILED ({len(problems)} problem(s))")
        return 1
    print(f"check_ranges: formats {doc['format']}, dt {doc['dt_format']}, relative positions "
          f"{doc['relpos_format']} as built; {checked} maxima of {len(results)} runs within the documented "
          f"ranges (headroom {100 * float(doc['headroom']):g} %, 0 saturations); {cells} table figures as measured; "
          f"{measured} figures of the Measured table (case 1) as measured")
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
        for sec in ("max", "unconverted_max"):
            for q in r[sec]:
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
                    r = by[(s, a)]
                    sec = "max" if q in r["max"] else "unconverted_max"
                    m, t = r[sec].get(q), r[sec + "_tail"].get(q)
                    pre = "" if sec == "max" else "not converted: plant "
                    row += " - |" if m is None else f" {pre}{m:.4g} ({t:.3g}) |"
        print(row)
    print()
    out = {}
    for s in scns:
        out[s] = {}
        for sec, dst in (("max", out[s]), ("unconverted_max", None)):
            d = dst if dst is not None else {}
            for q in names:
                vals = [by[(s, a)][sec][q] for a in ariths if (s, a) in by and q in by[(s, a)][sec]]
                if vals:
                    d[q] = round_up(max(vals))
            if dst is None and d:
                out[s]["unconverted"] = d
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
