"""Shared helpers of the dat-* tools: finding the generated LCM types, reading
logs, decoding by fingerprint, flattening messages, channel names, errors.

The generated Python LCM types (package ``dat``, made by ``make lcm-gen`` into
build/gen/python) are found, in this order:

1. the directory in the environment variable ``DAT_LCM_PYTHON``, if set;
2. whatever ``import dat`` finds on ``sys.path`` (the Makefile sets
   ``PYTHONPATH=build/gen/python``);
3. ``<repo>/build/gen/python``, relative to this file (tools/dat_tools/..).

If none of these holds the types, the tools stop with a message saying so.
"""

from __future__ import annotations

import collections
import importlib
import json
import math
import os
import re
import struct
import sys
from pathlib import Path

ENV_LCM_PYTHON = "DAT_LCM_PYTHON"
REPO_ROOT = Path(__file__).resolve().parents[2]
FALLBACK_GEN_PY = REPO_ROOT / "build" / "gen" / "python"

# The fixed channel contract: <prefix><NAME>.
CHANNEL_RE = re.compile(
    r"^(?P<prefix>.*?)(?P<name>(?:SENSOR|FILTER|COMMAND)_(?P<agent>\d+)|HELLO|TRUTH|EVENT)$"
)

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


class ToolError(Exception):
    """A user-facing error: printed as 'tool: error: message'; run_main exits 1 (dat-gains exits 2)."""


class StdoutError(ToolError):
    """A write to stdout failed (not a closed pipe): "cannot write stdout: ..."."""


class _Stdout:
    """sys.stdout while a tool runs: a failed write or flush (a full disk,
    ENOSPC; a file size limit, EFBIG) is a StdoutError, not a traceback; a
    closed pipe (BrokenPipeError) is passed on as it is."""

    def __init__(self, f):
        self._f = f

    def _guard(self, op, *args):
        try:
            return op(*args)
        except BrokenPipeError:
            raise
        except OSError as e:
            raise StdoutError(f"cannot write stdout: {e}") from e

    def write(self, s):
        return self._guard(self._f.write, s)

    def writelines(self, lines):
        return self._guard(self._f.writelines, lines)

    def flush(self):
        return self._guard(self._f.flush)

    def __getattr__(self, name):
        return getattr(self._f, name)


def _settle_stdout(f):
    """Flushes stdout f after an error; if that fails too (or for a closed
    pipe), points its descriptor at /dev/null, so that the interpreter's flush
    at exit is not a second error (a traceback-like 'Exception ignored')."""
    try:
        f.flush()
        return
    except OSError:
        pass
    try:
        fd = f.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file (a test's capture)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


_stdout_closed = False


def require_stdout(hint: str = ""):
    """For a tool whose data goes to stdout (dat-export's CSV, dat-inspect's table): a closed
    stdout would lose it, so it is the error 'cannot write stdout' (run_main sends what the
    other tools print there to /dev/null instead)."""
    if _stdout_closed:
        raise ToolError("cannot write stdout: it is closed" + (f" ({hint})" if hint else ""))


def parser(prog: str, doc: str):
    """An argparse parser whose --help is the tool's whole module docstring:
    its first paragraph as the description, and the rest after the options
    (what is read, what is printed, the exit status), but not the usage
    block (the paragraphs between the first and the first one that is not
    indented), which argparse prints itself."""
    import argparse

    paras = doc.strip("\n").split("\n\n")
    rest = paras[1:]
    while rest and rest[0].startswith("    "):
        rest = rest[1:]
    return argparse.ArgumentParser(prog=prog, description=paras[0], epilog="\n\n".join(rest) or None,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def run_main(prog, fn, argv=None, error_status=1):
    """Runs fn(argv) and turns ToolError into 'prog: error: message' on stderr
    and exit status error_status (1).  stdout is flushed before it returns: a
    write to it that fails is the error "cannot write stdout: ..." (exit
    error_status), while a closed pipe (`dat-export LOG | head`) is not an
    error: exit 0, quietly.  A closed stdout or stderr (`>&-`: Python makes it None) is
    written to /dev/null instead, as a closed pipe would take it, except where the tool's
    data goes there (require_stdout).  Ctrl-C is
    'prog: interrupted', exit 130, not a traceback."""
    global _stdout_closed
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")
    _stdout_closed = sys.stdout is None
    if _stdout_closed:
        sys.stdout = open(os.devnull, "w")
    real = sys.stdout
    sys.stdout = _Stdout(real)
    try:
        rc = fn(argv)
        sys.stdout.flush()
    except KeyboardInterrupt:
        sys.stdout = real
        print(f"\n{prog}: interrupted", file=sys.stderr)
        _settle_stdout(real)
        return 130
    except ToolError as e:
        sys.stdout = real
        print(f"{prog}: error: {e}", file=sys.stderr)
        _settle_stdout(real)
        return error_status
    except BrokenPipeError:  # e.g. `dat-inspect --decode X | head`
        sys.stdout = real
        _settle_stdout(real)
        return 0
    finally:
        if isinstance(sys.stdout, _Stdout):
            sys.stdout = real
    return 0 if rc is None else rc


# ---------------------------------------------------------------- LCM types
_dat_module = None


def _is_dat_types(mod) -> bool:
    return hasattr(mod, "truth_t") and hasattr(mod.truth_t, "_get_packed_fingerprint")


def load_dat_types():
    """Imports and returns the generated LCM package ``dat`` (see module doc)."""
    global _dat_module
    if _dat_module is not None:
        return _dat_module
    tried = []
    env = os.environ.get(ENV_LCM_PYTHON)
    candidates = []
    if env:
        candidates.append(Path(env))
    else:
        try:
            mod = importlib.import_module("dat")
            if _is_dat_types(mod):
                _dat_module = mod
                return mod
            tried.append(f"sys.path ({getattr(mod, '__file__', '?')} is not the generated dat package)")
            sys.modules.pop("dat", None)
        except ImportError:
            tried.append("sys.path/PYTHONPATH")
        candidates.append(FALLBACK_GEN_PY)
    for d in candidates:
        tried.append(str(d))
        if not (d / "dat" / "__init__.py").is_file():
            continue
        sys.path.insert(0, str(d))
        sys.modules.pop("dat", None)
        try:
            mod = importlib.import_module("dat")
        except ImportError as e:
            raise ToolError(f"cannot import the generated LCM types from {d}: {e}") from e
        if _is_dat_types(mod):
            _dat_module = mod
            return mod
    how = f"${ENV_LCM_PYTHON}={env}" if env else "PYTHONPATH and " + str(FALLBACK_GEN_PY)
    raise ToolError(
        "the generated Python LCM types (package 'dat') were not found "
        f"(looked in {how}; tried: {', '.join(tried)}); "
        f"run 'make lcm-gen' in {REPO_ROOT} or set {ENV_LCM_PYTHON} to the directory holding dat/"
    )


def type_registry():
    """{8-byte packed fingerprint: class} of every generated type."""
    dat = load_dat_types()
    reg = {}
    for name in sorted(dir(dat)):
        cls = getattr(dat, name)
        if isinstance(cls, type) and hasattr(cls, "_get_packed_fingerprint"):
            reg[cls._get_packed_fingerprint()] = cls
    return reg


def type_name(cls) -> str:
    mod = cls.__module__.split(".")[0]
    return f"{mod}.{cls.__name__}"


def decode(reg, data: bytes):
    """(class, message) for data; (None, None) if no type's fingerprint matches;
    (class, None) if one matches but the message does not decode (truncated or
    corrupt)."""
    cls = reg.get(bytes(data[:8]))
    if cls is None:
        return None, None
    try:
        return cls, cls.decode(bytes(data))
    except Exception:  # truncated or corrupt message
        return cls, None


def message_position(ev, last_step=None):
    """Where a message is, for messages: "log event N at byte B" (the event
    number of its header in the log, and the header's offset; nothing for a
    message heard live), and ", after step S" when the last good message
    before it on its channel had a step."""
    num, byte = getattr(ev, "num", None), getattr(ev, "byte", None)
    where = " ".join(([f"log event {num}"] if num is not None else [])
                     + ([f"at byte {byte}"] if byte is not None else []))
    after = f"after step {last_step}" if last_step is not None else ""
    return ", ".join(x for x in (where, after) if x)


def undecodable_summary(bad, total, what="message"):
    """The one warning line's text for the messages skipped as undecodable:
    bad = [(index on the channel, position, why)]."""
    first = "; ".join(f"{what} {k} ({pos}) {why}" if pos else f"{what} {k} {why}" for k, pos, why in bad[:3])
    return (f"skipped {len(bad)} undecodable {what}(s) of {total}: {first}"
            f"{' ...' if len(bad) > 3 else ''}")


def channel_messages(events, channel, reg, salvage=False, warn=None, hint=""):
    """Yields (event, class, message) for every event on `channel`, decoded by
    fingerprint.  A message no generated type decodes (an unknown fingerprint,
    or a known one whose data do not decode) is a ToolError naming it: its
    index on the channel, its log event number and byte, the step of the good
    message before it (hint is added, e.g. how to skip it); with `salvage` it
    is skipped, and when the channel is read to its end one line through
    warn(message) counts the skipped ones and names the first (a ToolError
    follows if none was left).  Messages name the log, for events read by
    read_log."""
    where = f"{events.path}: " if getattr(events, "path", None) is not None else ""
    index, last_step, bad = 0, None, []
    for ev in events:
        if ev.channel != channel:
            continue
        k, index = index, index + 1
        cls, msg = decode(reg, ev.data)
        if cls is not None and msg is not None:
            if "step" in getattr(msg, "__slots__", ()):
                last_step = msg.step
            yield ev, cls, msg
            continue
        why = (f"unknown fingerprint {bytes(ev.data[:8]).hex()} (not one of the generated dat types)"
               if cls is None else
               f"{type_name(cls)}'s fingerprint but does not decode ({len(ev.data)} bytes: truncated or corrupt)")
        pos = message_position(ev, last_step)
        if not salvage:
            raise ToolError(f"{where}channel {channel}: message {k}{f' ({pos})' if pos else ''} has {why}{hint}")
        bad.append((k, pos, "has " + why))
    if bad and warn is not None:
        warn(f"{where}channel {channel}: {undecodable_summary(bad, index)}")
    if bad and len(bad) == index:  # salvage skipped every one: nothing to print or export
        raise ToolError(f"no decodable messages on channel {channel} (all {index} undecodable)")


def _plain(v):
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, bytes):
        return list(v)
    return v


def msg_to_dict(msg) -> dict:
    """All fields of an LCM message, in declaration order; arrays as lists."""
    return {k: _plain(getattr(msg, k)) for k in msg.__slots__}


def flatten(d: dict):
    """[(column, value)]: scalars as is, arrays as name_i, name_i_j, ..."""
    out = []

    def rec(prefix, v):
        if isinstance(v, list):
            for i, x in enumerate(v):
                rec(f"{prefix}_{i}", x)
        else:
            out.append((prefix, v))

    for k, v in d.items():
        rec(k, v)
    return out


def fmt_float(x) -> str:
    """Deterministic, round-trip exact text of a number (repr of the float)."""
    if isinstance(x, bool):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    return repr(float(x))


def json_safe(v):
    """Replaces non-finite floats (not valid JSON) by the strings nan/inf/-inf."""
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, list):
        return [json_safe(x) for x in v]
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    return v


class JSONNumberError(ValueError):
    """A JSON input holds a number that is not a double: NaN, Infinity or
    -Infinity (Python's json takes them, JSON has none), or a number past the
    double range (1e999, which json.loads would read as inf).  key: where, as
    'max_pos_err', 'bounds.r_bar', 'initial_sums.x[0]' ('' for the top level);
    text: the number as written."""

    def __init__(self, key, text, why):
        self.key, self.text, self.why = key, text, why
        super().__init__(f"{f'{key!r}: ' if key else ''}{text} {why}")


class _Unrepresentable:
    def __init__(self, text, why):
        self.text, self.why = text, why


def loads_json(text):
    """json.loads(text), but a number that is not a finite double (NaN, Infinity,
    -Infinity, or a literal past the double range such as 1e999 or a 400-digit
    integer) is a JSONNumberError naming its key, not a float inf or nan taken
    for data (or an int that float() cannot convert).  JSONDecodeError as json's."""
    def constant(name):
        return _Unrepresentable(name, "is not JSON")

    def number(s, conv):
        v = conv(s)
        if abs(v) > sys.float_info.max:
            shown = s if len(s) <= 24 else f"{s[:12]}... ({len(s)} characters)"
            return _Unrepresentable(shown, "is beyond the double range (about 1.8e308 in magnitude)")
        return v

    doc = json.loads(text, parse_constant=constant, parse_float=lambda s: number(s, float),
                     parse_int=lambda s: number(s, int))

    def walk(v, key):
        if isinstance(v, _Unrepresentable):
            raise JSONNumberError(key, v.text, v.why)
        if isinstance(v, dict):
            for k, x in v.items():
                walk(x, f"{key}.{k}" if key else k)
        elif isinstance(v, list):
            for j, x in enumerate(v):
                walk(x, f"{key}[{j}]")

    walk(doc, "")
    return doc


# ---------------------------------------------------------------- channels, logs
def split_channel(channel: str):
    """(prefix, NAME) per the channel contract, or (None, channel) if it does not fit."""
    m = CHANNEL_RE.match(channel)
    if not m:
        return None, channel
    return m.group("prefix"), m.group("name")


# num, byte: the event number in the log's event header and the header's
# offset in the file (None for a message heard live), for messages.
Event = collections.namedtuple("Event", "channel utime data num byte", defaults=(None, None))


class LogEvents(list):
    """The events of a log file (a list), with ``torn_tail_bytes``: how many
    bytes after the last whole event were not a whole event (0 normally), and
    ``skipped``: [(byte, length)] of damaged stretches passed over (salvage)."""

    torn_tail_bytes = 0
    skipped = ()
    path = None  # the file read, for messages


def file_kind(p) -> str | None:
    """What p is when it exists but is not a regular file (following symlinks):
    "a directory", "a character device" (/dev/null), "a block device", "a named
    pipe", "a socket"; None for a regular file or a path that does not exist
    (or cannot be looked at: opening it then says why)."""
    import stat

    try:
        mode = os.stat(p).st_mode
    except (OSError, ValueError):
        return None
    for test, what in ((stat.S_ISREG, None), (stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a named pipe"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a file"


def not_regular(p, allow_pipe=False) -> str | None:
    """For an input file p that exists: "not a regular file (a character device)"
    (or the like) when it is not one, else None.  A named pipe (a shell's
    <(...), /dev/stdin from a pipe) passes with allow_pipe: read to its end, it
    is a file's text; a device passes never (/dev/null reads as empty, /dev/zero
    without end)."""
    kind = file_kind(p)
    if kind is None or (allow_pipe and kind == "a named pipe"):
        return None
    return f"not a regular file ({kind})"


def log_path(path) -> Path:
    """The log file for a LOG argument: the file itself, or RUN_DIR/log.lcm
    for a run directory (as dat-plot takes it)."""
    p = Path(path)
    return p / "log.lcm" if p.is_dir() else p


# An lcm-logger log is a sequence of events, each a 28-byte header (the sync
# word, event number, timestamp in us, channel length, data length; big
# endian) and then the channel name and the data. Read here, not by liblcm's
# reader: that one takes the first bad header for the end of the log (damage in
# the middle read as a shorter log) and crashes on some data lengths.
_SYNC = b"\xed\xa1\xda\x01"
_HDR = struct.Struct(">4sqqii")
_MAX_CHANNEL = 1000  # liblcm's reader refuses a channel length outside 1..999


def _header(buf, off, size):
    """(timestamp, channel length, data length, None) if a plausible event
    header that fits in the file starts at off, else (None, None, None, what is
    wrong with it, for the message)."""
    if size - off < _HDR.size:
        return None, None, None, f"{size - off} bytes, less than an event header"
    sync, _num, utime, clen, dlen = _HDR.unpack_from(buf, off)
    why = ("no event sync word" if sync != _SYNC
           else f"channel length {clen}" if not 0 < clen < _MAX_CHANNEL
           else f"data length {dlen}" if dlen < 0
           else f"an event of {clen + dlen} bytes that runs past the next event header"
           if off + _HDR.size + clen + dlen > size else None)
    return (None, None, None, why) if why else (utime, clen, dlen, None)


def _next_header(buf, start, size):
    """The offset of the next plausible event header at or after start, or None."""
    k = buf.find(_SYNC, start)
    while k >= 0:
        if _header(buf, k, size)[3] is None:
            return k
        k = buf.find(_SYNC, k + 1)
    return None


def read_log(path, warn=True, salvage=False):
    """All events of an lcm-logger log, in log order.

    - Bytes after the last whole event that hold no further event (a log cut
      off in the middle of a write: a crash, a full disk, a logger still
      writing) are left out; with `warn` a line on stderr says how many and
      where.
    - Damage with whole events after it (a bad header in the middle) is a
      ToolError naming the byte, unless `salvage`: then the damaged stretch is
      skipped up to the next event header, and a warning names each one."""
    import mmap

    p = log_path(path)
    why = not_regular(p)  # (mmap, below, needs a regular file)
    if why:
        if p != Path(path):
            raise ToolError(f"{p}: {why}, not a log file (in the directory {path})")
        raise ToolError(f"{path}: {why}, not a log file")
    if not p.is_file():
        if p != Path(path):
            raise ToolError(f"{p}: no such log file (the directory {path} has no log.lcm)")
        raise ToolError(f"{path}: no such log file")
    path = p
    events = LogEvents()
    events.path = p
    skipped = []
    try:
        with open(p, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size == 0:
                return events
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                head = bytes(buf[:4])
                off = 0
                while off < size:
                    utime, clen, dlen, why = _header(buf, off, size)
                    if why is None:
                        a = off + _HDR.size
                        channel = bytes(buf[a:a + clen]).decode("utf-8", "replace")
                        events.append(Event(channel, utime, bytes(buf[a + clen:a + clen + dlen]),
                                            _HDR.unpack_from(buf, off)[1], off))
                        off = a + clen + dlen
                        continue
                    nxt = _next_header(buf, off + 1, size)
                    if nxt is None:  # nothing whole follows: a torn tail
                        events.torn_tail_bytes = size - off
                        break
                    if not salvage:
                        raise ToolError(
                            f"{path}: corrupt log at byte {off}, after {len(events)} whole events ({why}); "
                            f"{size - off} bytes follow, with the next event header at byte {nxt} "
                            f"(--salvage skips the damage and reads on)")
                    skipped.append((off, nxt - off))
                    if warn:
                        print(f"warning: {path}: corrupt at byte {off} after {len(events)} whole events ({why}); "
                              f"skipped {nxt - off} bytes to the next event header", file=sys.stderr)
                    off = nxt
    except OSError as e:
        raise ToolError(f"{path}: cannot read: {e.strerror or e}") from e
    events.skipped = tuple(skipped)
    if not events and size > 0:
        if _SYNC.startswith(head):
            raise ToolError(f"{path}: no whole event: {size} bytes of a first event that was cut off")
        raise ToolError(f"{path}: not an LCM log (no events could be read)")
    if warn and events.torn_tail_bytes:
        end = size - events.torn_tail_bytes
        print(f"warning: {path}: {events.torn_tail_bytes} bytes after the last whole event (byte {end}) are not "
              f"a whole event (the log was cut off while being written); read {len(events)} events",
              file=sys.stderr)
    return events


# ---------------------------------------------------------------- step sequences
def infer_stride(steps):
    """The expected step difference of a sequence: the most common difference
    (ties: the smallest).  The final difference is left out when there are at
    least two, since the last message (e.g. TRUTH at the final step) may come
    early.  None for fewer than two steps or no positive difference."""
    diffs = [b - a for a, b in zip(steps, steps[1:])]
    if len(diffs) >= 2:
        diffs = diffs[:-1]
    diffs = [d for d in diffs if d > 0]
    if not diffs:
        return None
    c = collections.Counter(diffs)
    best = max(c.values())
    return min(d for d, k in c.items() if k == best)


def step_gaps(steps, stride):
    """[(after_step, next_step)] where the difference exceeds stride."""
    if stride is None:
        return []
    return [(a, b) for a, b in zip(steps, steps[1:]) if b - a > stride]
