"""dat-export: an SIL log (lcm-logger) to CSV.

    dat-export LOG|RUN_DIR [-o CSV] [--channel CHAN] [--truth-every N] [--utime]

LOG is an lcm-logger log; a run directory stands for its log.lcm (as for
dat-plot).  Default: the TRUTH messages (channel <prefix>TRUTH, type dat.truth_t), one CSV
row per message, sorted by step.  Columns:

    t, then for each agent i = 0..n-1:
        x{i}_0 .. x{i}_{p-1},  v{i}_0 .. v{i}_{p-1},
        r{i}_0 .. r{i}_{p-1},  vr{i}_0 .. vr{i}_{p-1}

i.e. agent-major: all of agent 0's columns (x, then v, then r, then vr, each
with its p components) before agent 1's.  Components beyond p = dim are not
written.  Numbers are written as Python's repr of the double (the shortest
text that reads back to the same double), so identical runs give
byte-identical files.

The export fails (exit status 1, message on stderr) when the log holds no
TRUTH, TRUTH of more than one run (different `run` fields or channel
prefixes), inconsistent n/dim, duplicate steps, or missing steps: a
difference between consecutive TRUTH steps larger than the TRUTH stride.
The stride (truth_every) is --truth-every N, or the run's summary.json next to
the log (`truth_every`, dat-batch's `truth_every_logged`; not when that
summary's `run` is not the log's: a summary of another run is named in a
warning and not used), or else the most
common step difference seen (the last difference, to the final step, may be
shorter; a log that lost every other TRUTH cannot be told from one with twice
the stride this way).  The first TRUTH must be at step 0 (the plant publishes
the initial state), and if the log has the run's EVENT "end", the last TRUTH
must be at its step (the final state); a log without it (cut off after the
run) is held to the summary.json of its run next to it instead, when that
says status "ok": the last TRUTH must be at its steps_done.
--allow-gaps turns missing steps into a warning (the rows present are written).
A TRUTH that does not decode (data that do not fit dat.truth_t, or another
fingerprint among the channel's dat.truth_t: a corrupt message) is an error
naming it (its index on the channel, log event number and byte, the step of
the TRUTH before it); --salvage --allow-gaps skips it with a warning (its row
is then missing: --salvage alone still refuses).

--channel CHAN exports every message of channel CHAN instead, decoded by its
fingerprint against the generated types, one row per message in log order,
with all fields flattened (arrays as name_i, name_i_j; columns from the union
over the messages, empty where a variable-length array is shorter).  --utime
adds the log timestamp (us) as the first column (and needs --channel;
--truth-every and --allow-gaps are for TRUTH only: with --channel they are a
usage error, exit 2).  A message that does not
decode is an error naming it, as for TRUTH; --salvage skips such messages
(one warning line counts them) and exports the rest.

Output goes to CSV (-o), or stdout (a closed pipe, as with `| head`, is not
an error).  -o naming the log itself (or a link to it) is refused; an -o
that cannot be opened (its directory missing, a directory itself) is one
error line naming it (exit 1), and nothing is created.
"""

from __future__ import annotations

import collections
import csv
import errno
import os
import stat
import struct
import sys
import tempfile

import numpy as np

from ._common import (
    ToolError,
    channel_messages,
    flatten,
    fmt_float,
    infer_stride,
    load_dat_types,
    log_path,
    message_position,
    msg_to_dict,
    parser,
    read_log,
    require_stdout,
    run_main,
    split_channel,
    step_gaps,
    type_name,
    type_registry,
    undecodable_summary,
)

TRUTH_FIELDS = ("x", "v", "r", "vr")


def truth_header(n: int, dim: int):
    cols = ["t"]
    for i in range(n):
        for f in TRUTH_FIELDS:
            cols += [f"{f}{i}_{k}" for k in range(dim)]
    return cols


class Truth(collections.namedtuple("Truth", "run step t n dim x v r vr u w")):
    """One TRUTH message; x, v, r, vr, u, w as [n, 3] numpy arrays (views of the
    log's bytes: a run of n = 1000 agents is held once, not as Python floats)."""


# dat.truth_t's encoding (lcm_types/dat_truth_t.lcm): the fingerprint, run
# (int32), step (int64), t (double), n (int32), dim (int8), then x, v, r, vr,
# u, w as n*3 doubles each, all big endian.
_TRUTH_HEAD = struct.Struct(">8siqdib")
_TRUTH_FIELDS = ("x", "v", "r", "vr", "u", "w")


def decode_truth(dat, data):
    """A Truth from an encoded dat.truth_t (the fingerprint already checked);
    the same values as dat.truth_t.decode (tools/tests check it), which is
    used, and raises, when the length does not fit the layout."""
    _fp, run, step, t, n, dim = _TRUTH_HEAD.unpack_from(data, 0) if len(data) >= _TRUTH_HEAD.size else (0,) * 6
    if n < 0 or len(data) != _TRUTH_HEAD.size + len(_TRUTH_FIELDS) * n * 3 * 8:
        m = dat.truth_t.decode(data)  # raises for a truncated or corrupt message
        return Truth(m.run, m.step, m.t, m.n, m.dim,
                     *(np.array(getattr(m, f), dtype=float).reshape(m.n, 3) for f in _TRUTH_FIELDS))
    a = np.frombuffer(data, dtype=">f8", offset=_TRUTH_HEAD.size).reshape(len(_TRUTH_FIELDS), n, 3)
    return Truth(run, step, t, n, dim, *a)


def collect_truth(events, truth_every=None, allow_gaps=False, warn=None, stride_from="", stride_run=None,
                  end_step=None, end_run=None, salvage=False, hint=""):
    """The run's TRUTH messages, validated and sorted by step (see module doc).
    With allow_gaps, missing steps are reported through warn(message) instead
    of raising ToolError (dat-plot; dat-export --allow-gaps). stride_from: where
    truth_every came from, for the message (e.g. " from summary.json");
    stride_run: the run truth_every is of (summary.json's run), or None: a
    stride of another run than the log's is not used (a warning says so).
    end_step, end_run: the final step of a run that completed and that run's
    number (summary.json's steps_done and run, see summary_of_log): used when
    end_run is the log's run and the log has no EVENT "end" (lost in a cut).
    A TRUTH that does not decode (data that do not fit dat.truth_t, or another
    fingerprint on a channel that also has dat.truth_t: a corrupt one) is a
    ToolError naming it (its index on the channel, log event and byte, the
    step before it; hint added), or with salvage skipped: one line through
    warn counts them, and the step it held is then missing (allow_gaps).
    Errors name the log (events.path of read_log's events)."""
    where = f"{events.path}: " if getattr(events, "path", None) is not None else ""
    dat = load_dat_types()
    fp = dat.truth_t._get_packed_fingerprint()
    msgs, channels, end_steps = [], set(), {}
    ev_fp = dat.event_t._get_packed_fingerprint()
    problems, good = [], set()
    index, last_step, bad = collections.Counter(), {}, []  # per TRUTH channel; bad: (channel, k, position, why)
    foreign = {}  # TRUTH channel: the first fingerprint on it that is not dat.truth_t's
    for ev in events:
        prefix, name = split_channel(ev.channel)
        if name == "EVENT" and ev.data[:8] == ev_fp:
            try:
                e = dat.event_t.decode(ev.data)
            except Exception as exc:
                if warn is not None:
                    warn(f"channel {ev.channel}: an undecodable dat.event_t ({message_position(ev)}: {exc}); "
                         "skipped")
                continue
            if e.kind == "end":
                end_steps[(prefix, e.run)] = e.step
        if name != "TRUTH":
            continue
        k = index[ev.channel]
        index[ev.channel] += 1
        if ev.data[:8] != fp:  # another system's channel of that name (a log of a shared bus), or corrupt
            fph = bytes(ev.data[:8]).hex()
            foreign.setdefault(ev.channel, fph)
            bad.append((ev.channel, k, message_position(ev, last_step.get(ev.channel)),
                        f"has fingerprint {fph}, not dat.truth_t's"))
            continue
        try:
            m = decode_truth(dat, ev.data)
        except Exception as e:
            bad.append((ev.channel, k, message_position(ev, last_step.get(ev.channel)),
                        f"does not decode as dat.truth_t ({len(ev.data)} bytes: truncated or corrupt: {e})"))
            continue
        good.add(ev.channel)
        last_step[ev.channel] = m.step
        channels.add(prefix)
        msgs.append(m)
    for c in sorted(set(foreign) - good):  # no dat.truth_t on it at all: another system's channel
        if warn is not None:
            warn(f"channel {c}: its messages are not dat.truth_t (fingerprint {foreign[c]}); skipped")
    bad = [b for b in bad if b[0] in good]
    for c in sorted({c for c, *_ in bad}):
        mine = [(k, pos, why) for ch, k, pos, why in bad if ch == c]
        if not salvage:
            k, pos, why = mine[0]
            raise ToolError(f"{where}channel {c}: TRUTH message {k}{f' ({pos})' if pos else ''} {why}{hint}")
        if warn is not None:
            warn(f"{where}channel {c}: {undecodable_summary(mine, index[c], 'TRUTH message')}")
    if not msgs:
        if not events and getattr(events, "path", None) is not None:
            raise ToolError(f"{where}empty file (0 bytes): no TRUTH messages")
        raise ToolError(f"{where}no TRUTH messages in the log (channel <prefix>TRUTH)")
    runs = sorted({m.run for m in msgs})
    if len(runs) > 1:
        raise ToolError(f"{where}the log holds TRUTH of {len(runs)} different runs (run ids {runs}); "
                        "export one run per log")
    if len(channels) > 1:
        raise ToolError(f"{where}the log holds TRUTH on several channels ({', '.join(sorted(p + 'TRUTH' for p in channels))})")
    if truth_every is not None and stride_run is not None and stride_run != runs[0]:
        if warn is not None:
            warn(f"truth_every{stride_from} is of run {stride_run}, the log's TRUTH of run {runs[0]} "
                 "(a summary of another run): not used, the stride is inferred")
        truth_every, stride_from = None, ""
    n, dim = msgs[0].n, msgs[0].dim
    if not (1 <= dim <= 3) or n < 1:
        raise ToolError(f"{where}TRUTH step {msgs[0].step}: bad n={n} or dim={dim}")
    for m in msgs:
        if (m.n, m.dim) != (n, dim):
            raise ToolError(f"{where}TRUTH step {m.step}: n={m.n} dim={m.dim} differ from n={n} dim={dim} before")
    msgs.sort(key=lambda m: m.step)
    steps = [m.step for m in msgs]
    dups = sorted({a for a, b in zip(steps, steps[1:]) if a == b})
    if dups:
        raise ToolError(f"{where}duplicate TRUTH steps: {dups[:10]}")
    stride = truth_every or infer_stride(steps)
    gaps = step_gaps(steps, stride)
    if stride is not None:
        lost = sum(-(-(b - a) // stride) - 1 for a, b in gaps)
        if steps[0] > 0:  # TRUTH(0), the initial state, and any after it before the first one here
            gaps.insert(0, ("start", steps[0]))
            lost += -(-steps[0] // stride)
    elif steps[0] > 0:  # one TRUTH (no stride inferred, none given), not TRUTH(0): that one at least is lost
        problems.append(f"{where}missing TRUTH steps: the only TRUTH is at step {steps[0]}, not 0 (the plant "
                        "publishes the initial state at step 0; no stride to count the lost ones by): "
                        f"start->{steps[0]}")
    if gaps:
        desc = ", ".join(f"{a}->{b}" for a, b in gaps[:10])
        problems.append(f"{where}missing TRUTH steps: {len(gaps)} gap(s) larger than the stride {stride} "
                        f"(truth_every{stride_from}), about {lost} message(s) lost: {desc}"
                        f"{' ...' if len(gaps) > 10 else ''}")
    end, end_from = end_steps.get((next(iter(channels)), runs[0])), ""
    if end is None and end_step is not None and end_run == runs[0]:
        # the log was cut off after the run completed: its EVENT end is lost, the summary has the end
        end, end_from = end_step, "steps_done of summary.json, status ok; "
    if end is not None and steps[-1] < end:
        problems.append(f"{where}missing TRUTH steps at the end: last TRUTH step {steps[-1]}, run ended at step "
                        f"{end} ({end_from}the plant publishes the final state at that step)")
    elif end is not None and steps[-1] > end:  # not lost: TRUTH the run's end does not account for
        problems.append(f"{where}TRUTH steps after the end: last TRUTH step {steps[-1]}, run ended at step "
                        f"{end} ({end_from}the plant publishes nothing after its final state)")
    for p in problems:
        if not allow_gaps:
            raise ToolError(p)
        if warn is not None:
            warn(p)
    return msgs


def write_truth_csv(msgs, out):
    n, dim = msgs[0].n, msgs[0].dim
    w = csv.writer(out, lineterminator="\n")
    w.writerow(truth_header(n, dim))
    for m in msgs:
        # agent-major: agent i's x, v, r, vr, each its dim components (fmt_float: repr of the double)
        block = np.stack([getattr(m, f) for f in TRUTH_FIELDS], axis=1)[:, :, :dim]
        w.writerow([fmt_float(m.t)] + [repr(x) for x in block.reshape(-1).tolist()])


def _cell(v):
    if isinstance(v, str):
        return v
    return fmt_float(v)


def write_channel_csv(events, channel, out, with_utime=False, salvage=False, warn=None):
    """Writes channel's messages as CSV to out; returns how many.  An
    undecodable message is an error naming it, or with salvage skipped (one
    line through warn counts them)."""
    reg = type_registry()
    rows, cols, seen, tname = [], [], set(), None
    for ev, cls, m in channel_messages(events, channel, reg, salvage=salvage, warn=warn,
                                       hint=" (--salvage skips undecodable messages and exports the rest)"):
        if tname is None:
            tname = type_name(cls)
        elif tname != type_name(cls):
            where = f"{events.path}: " if getattr(events, "path", None) is not None else ""
            raise ToolError(f"{where}channel {channel}: mixed types {tname} and {type_name(cls)} "
                            f"({message_position(ev)}; {len(rows)} messages before it)")
        flat = flatten(msg_to_dict(m))
        if with_utime:
            flat.insert(0, ("utime", ev.utime))
        for k, _ in flat:
            if k not in seen:
                seen.add(k)
                cols.append(k)
        rows.append(dict(flat))
    if not rows:
        have = sorted({ev.channel for ev in events})
        raise ToolError(f"no messages on channel {channel} (channels in the log: {', '.join(have) or 'none'})")
    w = csv.writer(out, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r[c]) if c in r else "" for c in cols])
    return len(rows)


def _open_output(path):
    """(file to write, its temporary path or None, the path it goes to) for -o
    path: a regular or new file (through a symlink, its target) by a temporary
    file beside it, renamed over it by the caller; a device or FIFO directly."""
    real = os.path.realpath(path)  # a symlink: its target is the file written
    st = os.stat(real) if os.path.exists(real) else None
    if st is not None and not stat.S_ISREG(st.st_mode):
        return open(real, "w", newline=""), None, real
    fd, tmp = tempfile.mkstemp(prefix=".dat-export-", suffix=".csv.tmp", dir=os.path.dirname(real))
    try:
        try:  # the file's mode, or what open() would give a new one, not mkstemp's 0600
            if st is not None:
                os.fchmod(fd, stat.S_IMODE(st.st_mode))
            else:
                umask = os.umask(0)
                os.umask(umask)
                os.fchmod(fd, 0o666 & ~umask)
        except OSError:
            pass  # a file system without modes: best effort
        return os.fdopen(fd, "w", newline=""), tmp, real
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise


def _open_error(output, e):
    """Why -o output could not be opened, without the temporary file's name
    that mkstemp's error carries: "[Errno 2] No such file or directory (no
    directory DIR)", "[Errno 21] Is a directory"."""
    why = f"[Errno {e.errno}] {e.strerror}" if e.errno is not None and e.strerror else str(e)
    parent = os.path.dirname(os.path.realpath(output)) or "."
    if e.errno == errno.ENOENT and not os.path.isdir(parent):
        return f"{why} (no directory {os.path.dirname(output) or parent})"
    return why


def summary_of_log(log):
    """What the summary.json next to log says of its run, for the checks:
    {"truth_every": the TRUTH stride (dat-sil's `truth_every`, dat-batch's
    `truth_every_logged`) or None, "run": that summary's `run` (the run number
    of its log's messages) or None (no summary, or one written before
    summary.json had it), "end_step": `steps_done` of a run whose status is
    "ok" (it completed: its final TRUTH is at that step), else None}."""
    from pathlib import Path

    from .summary import read_summary

    none = {"truth_every": None, "run": None, "end_step": None}
    try:
        _, s = read_summary(Path(log).parent / "summary.json")
    except ToolError:  # none, or not a summary: the stride is inferred
        return none
    if not isinstance(s, dict):
        return none

    def integer(v, lo):
        return v if isinstance(v, int) and not isinstance(v, bool) and v >= lo else None

    return {"truth_every": integer(s.get("truth_every_logged", s.get("truth_every")), 1),
            "run": integer(s.get("run"), 0),
            "end_step": integer(s.get("steps_done"), 0) if s.get("status") == "ok" else None}


def _refuse_output_onto_log(output, log):
    """-o naming the log itself (or a link to it, or another name of it) would
    replace the log by its CSV: a ToolError, by device and inode."""
    try:
        same = os.path.samestat(os.stat(output), os.stat(log))
    except OSError:  # no such output yet (or no log: read_log says so)
        return
    if same:
        raise ToolError(f"{output}: the output is the input log {log} (it would be replaced by the CSV); "
                        "give another -o")


def _main(argv):
    ap = parser("dat-export", __doc__)
    ap.add_argument("log", metavar="LOG|RUN_DIR",
                    help="lcm-logger log (e.g. build/sil/<name>/log.lcm), or the run directory holding log.lcm")
    ap.add_argument("-o", "--output", metavar="CSV", help="output file (default, or -: stdout)")
    ap.add_argument("--channel", metavar="CHAN", help="export this channel's messages (flattened) instead of TRUTH")
    ap.add_argument("--truth-every", type=int, metavar="N",
                    help="expected TRUTH stride (default: the summary.json next to the log, else inferred)")
    ap.add_argument("--utime", action="store_true", help="with --channel: add the log timestamp column")
    ap.add_argument("--allow-gaps", action="store_true",
                    help="missing TRUTH steps are a warning, not an error (the rows that exist are written)")
    ap.add_argument("--salvage", action="store_true", help="skip damaged stretches of the log (a bad event header with whole events after it) with a warning each, instead of stopping there; also skip undecodable messages (TRUTH: only with --allow-gaps), one warning counting them")
    a = ap.parse_args(argv)
    if a.truth_every is not None and a.truth_every < 1:
        ap.error("--truth-every must be >= 1")
    if a.utime and not a.channel:
        ap.error("--utime needs --channel (the TRUTH CSV's time column is the plant's t)")
    if a.channel:  # they were ignored without a word: a channel's messages are exported as they are
        for opt, given in (("--truth-every", a.truth_every is not None), ("--allow-gaps", a.allow_gaps)):
            if given:
                ap.error(f"{opt} applies only to the TRUTH export, not with --channel (a channel's messages "
                         "are exported as they are, gaps or not)")
    log = log_path(a.log)  # a run directory: its log.lcm
    if a.output == "-":  # as usual for a file argument: stdout, not a file named '-'
        a.output = None
    if not a.output:
        require_stdout("the CSV goes there; -o FILE writes it to a file")
    if a.output:
        _refuse_output_onto_log(a.output, log)
    events = read_log(a.log, salvage=a.salvage)  # (its message names a directory without log.lcm)
    if not events:
        raise ToolError(f"{log}: empty file (0 bytes): nothing to export")
    a.log = str(log)
    # -o a regular file (or a new one; through a symlink, its target): written
    # to a temporary file beside it and renamed over it when whole (no half
    # file, the old one kept if the export fails, no copy of the whole text in
    # memory). A device or a FIFO (/dev/null) is written as given: a rename
    # would replace it. stdout: written as it goes.
    out, tmp = (None if a.output else sys.stdout), None  # out: set once -o is open (stdout is not closed)
    try:
        if a.output:
            try:
                out, tmp, real = _open_output(a.output)
            except OSError as e:  # named as given: not the temporary file, nor a symlink's target
                raise ToolError(f"cannot write {a.output}: {_open_error(a.output, e)}") from None
        what = _export(a, events, out)
        if a.output:
            out.close()
        if tmp:
            os.replace(tmp, real)
            tmp = None
    except BrokenPipeError:
        if not a.output:
            raise  # a closed pipe (`dat-export LOG | head`): not an error (run_main: exit 0)
        raise ToolError(f"cannot write {a.output}: the reader closed the pipe") from None
    except OSError as e:
        raise ToolError(f"cannot write {a.output or 'stdout'}: {e}") from e
    finally:
        if a.output and out is not None and not out.closed:
            try:
                out.close()  # after a failed write, closing flushes the rest and fails again
            except OSError:
                pass
        if tmp:
            os.unlink(tmp)
    if a.output:
        print(f"dat-export: wrote {what} to {a.output}", file=sys.stderr)
    return 0


def _export(a, events, buf):
    """Writes the CSV a asks for to buf; returns what was written, for the message."""
    if a.channel:
        count = write_channel_csv(events, a.channel, buf, a.utime, salvage=a.salvage, warn=_warn)
        what = f"{count} messages of {a.channel}"
    else:
        every, source, run = a.truth_every, "", None
        summ = summary_of_log(a.log)
        if every is None:
            every, run = summ["truth_every"], summ["run"]
            source = " from summary.json" if every else ""
        # an undecodable TRUTH: skipped only with --salvage and --allow-gaps (its row is missing from the CSV)
        hint = (" (--salvage skips it only with --allow-gaps: the CSV would lack that TRUTH's row)" if a.salvage
                else " (--salvage --allow-gaps skips it: the CSV then lacks that TRUTH's row)")
        msgs = collect_truth(events, every, a.allow_gaps, warn=_warn, stride_from=source,
                             stride_run=run, end_step=summ["end_step"], end_run=summ["run"],
                             salvage=a.salvage and a.allow_gaps, hint=hint)
        write_truth_csv(msgs, buf)
        what = f"{len(msgs)} TRUTH rows (steps {msgs[0].step}..{msgs[-1].step}, n={msgs[0].n}, p={msgs[0].dim})"
    return what


def _warn(message):
    print(f"dat-export: warning: {message}", file=sys.stderr)


def main(argv=None):
    return run_main("dat-export", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
