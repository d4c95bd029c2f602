"""dat-inspect: what is in an SIL log (or on the LCM bus), like lcm-spy.

    dat-inspect LOG|RUN_DIR                     a table, one row per channel
    dat-inspect LOG|RUN_DIR --decode CHANNEL    each message of CHANNEL as one JSON line
    dat-inspect --live [--url URL] [--seconds S]   listen S seconds, then the table

A run directory stands for its log.lcm (as for dat-plot).

Table columns, per channel:
  type     the LCM type, matched by the 8-byte fingerprint at the start of each
           message against every generated dat type ("?" if none matches;
           several types are listed if the channel mixes them)
  count    messages
  rate_hz  mean rate, (count - 1) / (last - first)
  stride   for types with a `step` field (except dat.event_t, sent only at
           start/end/abort: its messages are left out, also on a channel it
           shares with other types): the expected step difference, the most
           common one (1 for per-step channels, truth_every for TRUTH)
  gaps     step differences larger than the stride, in arrival order
  missing  messages those gaps lack (sum of ceil(diff/stride) - 1)
  dup      step differences <= 0 (repeats or reordering)
  steps    distinct step values seen (what a lossless per-step channel must
           match: the run's step count; TRUTH: steps / truth_every + 1)
  first_s, last_s   first/last timestamp, s after the log's first event

--json prints the same table as one JSON object (channel -> its row, numbers
as numbers, absent columns as null) for scripts and tests.

--decode prints all fields of each message (arrays as lists) as one JSON
object per line, in log order (non-finite numbers as "nan"/"inf"/"-inf").
A message that does not decode (an unknown fingerprint, or data that do not
fit its type) is an error naming it: its index on the channel, its log event
number and byte, and the step of the message before it; with --salvage such
messages are skipped, one warning line counting them, and the rest printed.

--live subscribes to every channel on URL (default the LCM default group
with ttl=0, udpm://239.255.76.67:7667?ttl=0; only ttl=0 is accepted, so
nothing leaves the host; a udpm URL without ttl is opened with ttl=0, as
dat-sil takes it).  --seconds S: a finite number, 0 < S <= 1e6 (Ctrl-C stops
earlier and keeps what was heard; a failure to receive, a socket error, is an
error, exit 1).  --url and --seconds without --live, --salvage
with --live but without --decode, and --json with --decode are usage errors
(exit 2): they would do nothing.
"""

from __future__ import annotations

import collections
import datetime
import json
import math
import re
import signal
import sys
import threading
import time

from ._common import (
    DEFAULT_LCM_URL,
    Event,
    ToolError,
    channel_messages,
    decode,
    infer_stride,
    json_safe,
    msg_to_dict,
    parser,
    read_log,
    require_stdout,
    run_main,
    type_name,
    type_registry,
)


MAX_SECONDS = 1e6  # --live --seconds: at most this (11.6 days)


class ChannelStats:
    def __init__(self, name):
        self.name = name
        self.count = 0
        self.types = collections.Counter()
        self.first = None
        self.last = None
        self.steps = []
        self.bytes = 0

    def add(self, utime, cls, msg, size):
        self.count += 1
        self.bytes += size
        self.types["?" if cls is None else type_name(cls) if msg is not None else f"{type_name(cls)} (undecodable)"] += 1
        if self.first is None:
            self.first = utime
        self.last = utime
        # steps: of the decodable messages of a stepped type; dat.event_t's (sent only at
        # start/end/abort) are left out, on a channel of its own or one it shares
        if msg is not None and "step" in getattr(msg, "__slots__", ()) and type_name(cls) != "dat.event_t":
            self.steps.append(msg.step)

    def rate_hz(self):
        if self.count < 2 or self.last <= self.first:
            return None
        return (self.count - 1) / ((self.last - self.first) * 1e-6)

    def step_stats(self):
        """(stride, gaps, missing, dup) over the messages with a step (see add),
        or None if there are none (no type with a step, or only dat.event_t,
        whose steps are sparse by nature)."""
        if not self.steps:
            return None
        st = infer_stride(self.steps)
        gaps = missing = dup = 0
        for a, b in zip(self.steps, self.steps[1:]):
            d = b - a
            if d <= 0:
                dup += 1
            elif st is not None and d > st:
                gaps += 1
                missing += -(-d // st) - 1
        return st, gaps, missing, dup

    def distinct_steps(self):
        ss = self.step_stats()
        return None if ss is None else len(set(self.steps))

    def as_dict(self, t0):
        r = self.rate_hz()
        ss = self.step_stats()
        st, gaps, missing, dup = ss if ss is not None else (None, None, None, None)
        return {"type": self.type_str(), "count": self.count, "rate_hz": r, "stride": st,
                "gaps": gaps, "missing": missing, "dup": dup, "steps": self.distinct_steps(),
                "first_s": (self.first - t0) * 1e-6, "last_s": (self.last - t0) * 1e-6}

    def type_str(self):
        return "+".join(t for t, _ in self.types.most_common())


def gather(events, reg=None):
    reg = reg or type_registry()
    stats = {}
    for ev in events:
        cls, msg = decode(reg, ev.data)
        s = stats.get(ev.channel)
        if s is None:
            s = stats[ev.channel] = ChannelStats(ev.channel)
        s.add(ev.utime, cls, msg, len(ev.data))
    return stats


def _chan_key(name):
    # natural order: SENSOR_2 before SENSOR_10
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def format_table(stats, t0=None):
    if not stats:
        return "no messages\n"
    if t0 is None:
        t0 = min(s.first for s in stats.values())
    rows = [("channel", "type", "count", "rate_hz", "stride", "gaps", "missing", "dup", "steps",
             "first_s", "last_s")]
    for name in sorted(stats, key=_chan_key):
        s = stats[name]
        r = s.rate_hz()
        ss = s.step_stats()
        if ss is None:
            stride = gaps = missing = dup = steps = "-"
        else:
            stride = "-" if ss[0] is None else str(ss[0])
            gaps, missing, dup = (str(x) for x in ss[1:])
            steps = str(s.distinct_steps())
        rows.append((name, s.type_str(), str(s.count), "-" if r is None else f"{r:.1f}",
                     stride, gaps, missing, dup, steps,
                     f"{(s.first - t0) * 1e-6:.6f}", f"{(s.last - t0) * 1e-6:.6f}"))
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = []
    for r in rows:
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1])]
        cells += [x.rjust(w) for x, w in zip(r[2:], widths[2:])]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines) + "\n"


def describe(events, stats):
    t0 = min(ev.utime for ev in events)
    t1 = max(ev.utime for ev in events)
    start = datetime.datetime.fromtimestamp(t0 * 1e-6, datetime.timezone.utc)
    return (f"{len(events)} messages on {len(stats)} channels, {(t1 - t0) * 1e-6:.3f} s, "
            f"starting {start.isoformat(timespec='microseconds')}\n")


def _warn(message):
    print(f"dat-inspect: warning: {message}", file=sys.stderr)


def decode_lines(events, channel, out, reg=None, salvage=False):
    """Writes channel's messages as JSON lines to out; returns how many.  An
    undecodable message is an error naming it, or with salvage skipped (one
    warning line counts them)."""
    reg = reg or type_registry()
    count = 0
    for _ev, _cls, msg in channel_messages(events, channel, reg, salvage=salvage, warn=_warn,
                                           hint=" (--salvage skips undecodable messages and decodes the rest)"):
        out.write(json.dumps(json_safe(msg_to_dict(msg)), allow_nan=False) + "\n")
        count += 1
    if count == 0:
        have = sorted({ev.channel for ev in events}, key=_chan_key)
        raise ToolError(f"no messages on channel {channel} (channels: {', '.join(have) or 'none'})")
    return count


def check_url(url: str) -> str:
    """Only udpm with ttl=0 (or non-network providers) are allowed.  Returns
    the URL to open: a udpm URL without ttl (ttl 0, as dat-sil takes it and
    liblcm defaults) gets ttl=0 spelled out, so that it cannot depend on a
    library's default."""
    if url.startswith("udpm://"):
        ttls = re.findall(r"[?&]ttl=([^&]*)", url)  # all of them: liblcm takes the last
        if not ttls:
            return url + ("&" if "?" in url else "?") + "ttl=0"
        if ttls != ["0"]:
            raise ToolError(f"refusing LCM URL {url!r}: udpm needs ttl=0 (e.g. {DEFAULT_LCM_URL})")
    elif not url.startswith("memq://"):
        raise ToolError(f"refusing LCM URL {url!r}: only udpm://...?ttl=0 or memq:// are supported")
    return url


class Heard(list):
    """The events heard live; ``interrupted``: stopped by Ctrl-C before the time was up."""

    interrupted = False


def listen(lc, seconds, on_ready=None, clock=time.monotonic):
    """Collects every message on lc for `seconds` (or until Ctrl-C, as lcm-spy
    stops: what was heard is kept); returns [Event].
    on_ready() is called once subscribed (tests publish from it)."""
    events = Heard()

    def handler(channel, data):
        events.append(Event(channel, int(time.time() * 1e6), bytes(data)))

    # Ctrl-C: liblcm's select is interrupted and handle_timeout raises OSError
    # (not KeyboardInterrupt), so SIGINT only sets a flag the loop looks at
    stop = []
    ours = threading.current_thread() is threading.main_thread()  # signal handlers: main thread only
    old = signal.getsignal(signal.SIGINT) if ours else None  # None too for a handler installed from C
    sub = None
    try:
        if ours:
            signal.signal(signal.SIGINT, lambda _sig, _frame: stop.append(1))
        sub = lc.subscribe(".*", handler)
        if on_ready is not None:
            on_ready()
        end = clock() + seconds
        while not stop:
            left = end - clock()
            if left <= 0:
                break
            try:
                lc.handle_timeout(max(1, min(100, int(left * 1000))))
            except OSError:
                time.sleep(0.01)  # a call that runs the pending Python signal handler (SIGINT: ours)
                if not stop:
                    raise
    except KeyboardInterrupt:  # raised by a handler other than ours
        stop.append(1)
    finally:
        if sub is not None:
            lc.unsubscribe(sub)
        if ours:
            signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)
    events.interrupted = bool(stop)
    return events


def _main(argv):
    ap = parser("dat-inspect", __doc__)
    ap.add_argument("log", nargs="?", metavar="LOG|RUN_DIR", help="lcm-logger log, or the run directory holding log.lcm")
    ap.add_argument("--decode", metavar="CHANNEL", help="print CHANNEL's messages as JSON lines")
    ap.add_argument("--json", action="store_true", help="print the table as one JSON object")
    ap.add_argument("--live", action="store_true", help="listen on the LCM bus instead of reading a log")
    # (default None: given without --live, they are refused, not ignored)
    ap.add_argument("--url", help=f"with --live (default {DEFAULT_LCM_URL})")
    ap.add_argument("--seconds", type=float, metavar="S", help="with --live: how long (default 5)")
    ap.add_argument("--salvage", action="store_true", help="skip damaged stretches of the log (a bad event header with whole events after it) with a warning each, instead of stopping there; with --decode, also skip the channel's undecodable messages (one warning counts them)")
    a = ap.parse_args(argv)
    if a.live == (a.log is not None):
        ap.error("give either LOG or --live")
    # an option of the other mode was ignored without a word (dat-inspect LOG --seconds 3)
    if not a.live:
        for opt, v in (("--seconds", a.seconds), ("--url", a.url)):
            if v is not None:
                ap.error(f"{opt} applies only with --live (a LOG is read whole)")
    elif a.salvage and not a.decode:
        ap.error("--salvage applies to a LOG, or with --live to --decode's undecodable messages")
    if a.json and a.decode:
        ap.error("--json applies only to the table, not with --decode (its lines are JSON already)")
    a.url = DEFAULT_LCM_URL if a.url is None else a.url
    a.seconds = 5.0 if a.seconds is None else a.seconds
    require_stdout("the table or the messages go there")
    if a.live:
        if not (math.isfinite(a.seconds) and 0 < a.seconds <= MAX_SECONDS):  # nan, inf, 1e400: a traceback
            ap.error(f"--seconds must be a finite number of seconds, > 0 and at most {MAX_SECONDS:g} "
                     f"({MAX_SECONDS / 86400:.1f} days; Ctrl-C stops earlier), got {a.seconds:g}")
        a.url = check_url(a.url)
        import lcm

        try:
            lc = lcm.LCM(a.url)
        except Exception as e:
            raise ToolError(f"cannot open LCM {a.url}: {e}") from e
        try:
            events = listen(lc, a.seconds, on_ready=lambda: print(f"listening on {a.url} for {a.seconds:g} s ...",
                                                                  file=sys.stderr, flush=True))
        except OSError as e:  # liblcm's handle_timeout on a socket error (a Ctrl-C is not one: listen keeps that)
            raise ToolError(f"cannot receive from LCM {a.url}: {e.strerror or e}") from e
        if events.interrupted:
            print(f"dat-inspect: interrupted: what was heard until then ({len(events)} messages)", file=sys.stderr)
    else:
        events = read_log(a.log, salvage=a.salvage)
    rc = 130 if getattr(events, "interrupted", False) else 0
    if a.decode:
        decode_lines(events, a.decode, sys.stdout, salvage=a.salvage)
        return rc
    stats = gather(events) if events else {}
    if a.json:  # the same keys for an empty log
        t0 = min((st.first for st in stats.values()), default=0)
        doc = {"messages": len(events), "channels": {name: stats[name].as_dict(t0)
                                                      for name in sorted(stats, key=_chan_key)}}
        if not a.live:  # a log file: the bytes after its last whole event (0 unless it was cut off),
            doc["torn_tail_bytes"] = events.torn_tail_bytes  # and the damaged stretches --salvage skipped
            doc["skipped"] = [{"byte": b, "bytes": k} for b, k in events.skipped]
        print(json.dumps(doc, indent=1))
        return rc
    if not events:
        print("no messages")
        return rc
    sys.stdout.write(describe(events, stats))
    sys.stdout.write(format_table(stats))
    return rc


def main(argv=None):
    return run_main("dat-inspect", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
