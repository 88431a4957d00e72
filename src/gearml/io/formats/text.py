"""Delimited text: CSV, TSV and TXT, plain or gzip-compressed.

Format: RFC 4180 CSV and its relatives as DAQ software and spreadsheets write them: the
delimiter (``,``, ``;``, tab or runs of whitespace) and decimal mark (``.`` or ``,``) are
sniffed from the head, as are an optional header line (the channel names; a ``time_s``
column is the time axis) and a preamble of text lines before it. Text columns (labels,
timestamps) are not channels. UTF-8 (with or without BOM), UTF-16 with BOM (Excel's
"Unicode text") and Latin-1 are read; gzip (RFC 1952) is detected by its magic bytes,
whatever the name says.

Every line must have the header's number of fields (``ragged`` names the line); a cell
that is not a number in a selected column is ``non_numeric`` with its line, never
skipped. pandas parses the data lines (C engine); the counting and sniffing here exist
because pandas pads short rows with NaN and guesses differently.

Whole read: the (decompressed) bytes parsed at once. Streamed: no random access, so the
head is sniffed by the whole read's own code and the selected columns are then parsed
block by block (:data:`TEXT_BLOCK_BYTES` of text at a time) into a spool; the file's
SHA-256 is computed in the same pass.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import warnings
import zlib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from gearml.io.pipeline import (
    MAX_CHANNELS,
    TIME_NAME,
    BadCells,
    Options,
    Parsed,
    bad_cells_error,
    select_channels,
    unique_names,
)
from gearml.io import sources  # sources.READ_BLOCK_BYTES read at call time (a tunable)
from gearml.io.errors import RecordingReadError, fail, show
from gearml.io.sources import OpenContext

__all__ = ["TEXT_BLOCK_BYTES", "open_text", "open_text_gz", "read_text", "read_text_gz"]

#: Text parsed per block when streaming: parsing costs ~6x the block in temporaries.
TEXT_BLOCK_BYTES = 8 << 20
#: A text line longer than this is not a recording row (a binary file named .csv).
_MAX_LINE_BYTES = 64 << 20
#: The head sniffed for encoding, delimiter, decimal mark, header and preamble.
_SNIFF_BYTES = 64 * 1024
_GZIP_MAGIC = b"\x1f\x8b"
# (delimiter, decimal) candidates in order of preference; None = runs of whitespace.
_CSV_CANDIDATES: tuple[tuple[str | None, str], ...] = (
    (",", "."), (";", "."), ("\t", "."), (None, "."), (";", ","), ("\t", ","), (None, ","))
_NAN_LITERALS = {"nan", "+nan", "-nan"}
_WS_TABLE = np.zeros(256, dtype=bool)
_WS_TABLE[[9, 10, 11, 12, 13, 32]] = True


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    s = line.rstrip(" \r" if delim == "\t" else " \r\t")
    toks = s.split(delim)
    if len(toks) > 1 and not toks[-1].strip():  # a trailing delimiter is not a field
        toks.pop()
    return toks


def _is_number(tok: str, decimal: str) -> bool:
    t = tok.strip()
    if len(t) >= 2 and t[0] == t[-1] == '"':
        t = t[1:-1].strip()
    if not t or "_" in t:  # Python's float() takes 1_000; pandas does not
        return False
    if decimal == ",":
        if "." in t:
            return False
        t = t.replace(",", ".")
    try:
        float(t)
    except ValueError:
        return False
    return True


def _gzip_notes(gz: bool, named_gz: bool) -> list[str]:
    if gz and not named_gz:
        return ["gzip-compressed content in a file not named .gz; decompressed"]
    if named_gz and not gz:
        # Browsers and some servers decompress on download but keep the name.
        return ["named .gz but not gzip-compressed; read as plain text"]
    return []


def _truncated_gzip(path: Path, n_compressed: int, e: Exception) -> RecordingReadError:
    return fail(path, "truncated_gzip", f"gzip stream truncated or corrupt after {n_compressed} "
                f"compressed bytes ({type(e).__name__}: {e}); was the file still being copied?",
                value=n_compressed)


def _empty_error(path: Path, named_gz: bool, n: int) -> RecordingReadError:
    return fail(path, "empty_file", "no content (only whitespace after decompression)"
                if named_gz else "no content (only whitespace)", value=n)


def _decode_text(path: Path, data: bytes) -> tuple[bytes, str, list[str]]:
    notes = []
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):  # Excel "Unicode text" export is UTF-16
        try:
            data = data.decode("utf-16").encode("utf-8")
        except UnicodeDecodeError as e:
            raise fail(path, "corrupt", f"invalid UTF-16 text at byte {e.start}",
                       value=data[e.start:e.start + 4]) from None
        notes.append("decoded from UTF-16")
    elif data[:3] == b"\xef\xbb\xbf":
        data = data[3:]
    nul = data.find(b"\x00", 0, _SNIFF_BYTES)
    if nul >= 0:
        raise fail(path, "corrupt", f"binary content (NUL byte at offset {nul}) in a text file",
                   value=data[max(0, nul - 8):nul + 8], offset=nul)
    try:
        data[:_SNIFF_BYTES].decode("utf-8")
        encoding = "utf-8"
    except UnicodeDecodeError as e:
        # A cut multi-byte character at the sniff boundary is still UTF-8.
        encoding = "utf-8" if e.start >= _SNIFF_BYTES - 4 else "latin-1"
    return data, encoding, notes


def _gunzip(path: Path, data: bytes, max_bytes: int | None) -> bytes:
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(data)) as gz:
            out = gz.read() if max_bytes is None else gz.read(max_bytes + 1)
    except (EOFError, gzip.BadGzipFile, zlib.error) as e:
        raise _truncated_gzip(path, len(data), e) from e
    except MemoryError:
        raise fail(path, "too_large", "out of memory decompressing; set max_bytes",
                   value=len(data)) from None
    if max_bytes is not None and len(out) > max_bytes:
        raise fail(path, "too_large", f"decompresses to > max_bytes={max_bytes} bytes",
                   value=len(out), limit=max_bytes)
    return out


def _head(path: Path, data: bytes) -> bytes:
    """The whole lines in the first :data:`_SNIFF_BYTES` of ``data`` -- or, when its first
    line is longer (a long header, a signal written as one row), that line and the whole
    lines in the :data:`_SNIFF_BYTES` after it: sniffing a cut line would count its fields
    wrong and report the full line as ragged against itself."""
    head = data[:_SNIFF_BYTES]
    if len(data) <= _SNIFF_BYTES:
        return head
    if b"\n" not in head:
        nl = data.find(b"\n", _SNIFF_BYTES, _MAX_LINE_BYTES)
        if nl < 0:
            if len(data) > _MAX_LINE_BYTES:
                raise _long_line(path, 0)
            return data
        head = data[:nl + 1 + _SNIFF_BYTES]
        if len(head) == len(data):
            return head
    return head[: head.rindex(b"\n")]


def _long_line(path: Path, line0: int) -> RecordingReadError:
    return fail(path, "corrupt", f"line {line0 + 1} is longer than {_MAX_LINE_BYTES} bytes: not a "
                "text recording", value=line0 + 1)


def _sniff(head_lines: list[str]) -> tuple[str | None, str, int, int]:
    """Choose (delimiter, decimal, n_fields, n_numeric) from the data-like part of the head.

    The second half of the head's non-blank lines is scored, so a text preamble and a
    header do not vote. Each candidate scores (numeric - non-numeric tokens) over the
    lines that have its most common field count; the best score wins, ties go to the
    earlier candidate (comma before semicolon, '.' before ',').
    """
    nonblank = [ln for ln in head_lines if ln.strip()]
    sample = nonblank[len(nonblank) // 2:][:50]
    best = None
    for delim, dec in _CSV_CANDIDATES:
        toks = [_split(ln, delim) for ln in sample]
        counts = Counter(len(t) for t in toks)
        n = max(counts, key=lambda c: (counts[c], c))
        nums = [sum(_is_number(x, dec) for x in t) for t in toks if len(t) == n]
        score = sum(2 * k - n for k in nums)
        k_mode = Counter(nums).most_common(1)[0][0]
        if best is None or score > best[0]:
            best = (score, delim, dec, n, k_mode)
    assert best is not None
    return best[1], best[2], best[3], best[4]


def _field_counts(body: bytes, delim: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(fields per line, non-blank mask) for '\\n'-separated lines, vectorised.

    Counting here rather than trusting the parser: pandas raises on a row with too many
    fields but silently pads a short row with NaN, which would surface later as a
    misleading non-finite sample instead of the ragged line it is.
    """
    b = np.frombuffer(body, dtype=np.uint8)
    nl = np.flatnonzero(b == 10)
    starts = np.concatenate(([0], nl + 1))
    ends = np.concatenate((nl, [b.size]))
    ws = _WS_TABLE[b]
    run = ~ws
    run[1:] &= ws[:-1]  # first byte of each run of non-whitespace
    run_pos = np.flatnonzero(run)
    runs = np.searchsorted(run_pos, ends) - np.searchsorted(run_pos, starts)
    nonblank = runs > 0
    if delim is None:
        return runs, nonblank
    dpos = np.flatnonzero(b == ord(delim))
    fields = np.searchsorted(dpos, ends) - np.searchsorted(dpos, starts) + 1
    # Trailing delimiter (after trailing blanks) does not make a field, as in _split.
    strip = np.zeros(256, dtype=bool)
    strip[[13, 32] + ([] if delim == "\t" else [9])] = True
    p = ends - 1
    for _ in range(16):
        m = (p >= starts) & strip[b[np.clip(p, 0, None)]] if b.size else np.zeros_like(p, bool)
        if not m.any():
            break
        p = np.where(m, p - 1, p)
    last = b[np.clip(p, 0, None)] if b.size else np.zeros_like(p, np.uint8)
    trailing = nonblank & (p >= starts) & (last == ord(delim)) & (fields > 1)
    return fields - trailing, nonblank


def _data_lines(path: Path, body: bytes, delim: str | None, n: int, line0: int, i0: int,
                encoding: str) -> np.ndarray:
    """1-based file line of each non-blank line of ``body`` (whose first line is file line
    ``line0 + 1``); a line without ``n`` fields (those of line ``i0 + 1``) is ``ragged``."""
    fields, nonblank = _field_counts(body, delim)
    bad = np.flatnonzero(nonblank & (fields != n))
    if bad.size:
        ln = int(bad[0])
        text = body.split(b"\n", ln + 1)[ln].decode(encoding, errors="replace").strip()
        raise fail(path, "ragged", f"line {line0 + ln + 1} has {int(fields[ln])} fields, expected "
                   f"{n} (as line {i0 + 1}): {show(text)} ({bad.size} ragged lines)",
                   value=text, line=line0 + ln + 1, fields=int(fields[ln]), expected=n)
    return line0 + 1 + np.flatnonzero(nonblank)


def _parse_csv(path: Path, body: bytes, encoding: str, kw: dict, notes: list[str]):
    """``pd.read_csv`` of the data lines, in ``encoding`` else Latin-1 (noted)."""
    import pandas as pd  # lazy: slow to import, and only text files need it

    for enc in dict.fromkeys([encoding, "latin-1"]):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                df = pd.read_csv(io.BytesIO(body), encoding=enc, **kw)
        except UnicodeDecodeError:
            continue
        except pd.errors.ParserError as e:  # e.g. quotes spanning lines
            raise fail(path, "ragged", f"CSV parser: {e}".strip(), value=str(e).strip()) from e
        note = f"not valid {encoding}; read as {enc}"
        if enc != encoding and note not in notes:
            notes.append(note)
        return df
    raise fail(path, "corrupt", "text is neither UTF-8 nor Latin-1", value=encoding)


def read_text(path: Path, data: bytes, opts: Options) -> Parsed:
    """The whole file's bytes (gzip content decompressed) -> numeric columns, time axis."""
    return _read_text(path, data, opts, named_gz=False)[0]


def read_text_gz(path: Path, data: bytes, opts: Options) -> Parsed:
    """:func:`read_text` of a file named ``.gz`` (plain content is read too, noted)."""
    return _read_text(path, data, opts, named_gz=True)[0]


def _read_text(path: Path, data: bytes, opts: Options, *,
               named_gz: bool) -> tuple[Parsed, list[str]]:
    """(parsed, the names of all the file's columns)."""
    gz = data[:2] == _GZIP_MAGIC
    notes = _gzip_notes(gz, named_gz)
    if gz:
        data = _gunzip(path, data, opts.max_bytes)
    if not data.strip():
        raise _empty_error(path, named_gz, len(data))
    data, encoding, more = _decode_text(path, data)
    notes += more
    if not data.strip():   # only a byte-order mark (and blanks)
        raise _empty_error(path, named_gz, len(data))

    head = _head(path, data)
    byte_lines = head.split(b"\n")
    lines = [bl.decode(encoding, errors="replace") for bl in byte_lines]
    nonblank_idx = [i for i, ln in enumerate(lines) if ln.strip()]
    if not nonblank_idx:   # only characters str.strip() takes for blanks (\x1c-\x1f, \x85, ...)
        raise _empty_error(path, named_gz, len(data))
    delim, dec, n, k = _sniff(lines)

    if k == 0:
        first = lines[nonblank_idx[0]].strip()
        if len(nonblank_idx) == 1:
            raise fail(path, "no_rows", f"no data rows, only the line {show(first)}",
                       value=first, line=nonblank_idx[0] + 1)
        i = nonblank_idx[len(nonblank_idx) // 2]
        tok = _split(lines[i], delim)[0].strip()
        raise fail(path, "non_numeric", f"no numeric data found; line {i + 1} starts with "
                   f"{show(tok)}", value=tok, line=i + 1)

    # Data start: first non-blank line shaped like the sampled data lines.
    info = {}
    i0 = None
    for i in nonblank_idx:
        toks = _split(lines[i], delim)
        num = sum(_is_number(t, dec) for t in toks)
        info[i] = (toks, num)
        if len(toks) == n and num == k:
            i0 = i
            break
    assert i0 is not None  # the sampled lines themselves qualify
    if i0 == nonblank_idx[0] and n >= 2 and len(nonblank_idx) > 1:
        # pandas' DataFrame(arr).to_csv() writes column numbers "0,1,2" as the header; a
        # real first sample row is never exactly 0, 1, ..., n-1 (or 1..n).
        toks = [t.strip().strip('"') for t in info[i0][0]]
        if toks in ([str(j) for j in range(n)], [str(j) for j in range(1, n + 1)]):
            nxt = nonblank_idx[1]
            if len(_split(lines[nxt], delim)) == n:
                notes.append(f"first line {lines[i0].strip()!r} taken as a header of column numbers")
                i0 = nxt
    before = [i for i in nonblank_idx if i < i0]
    names = [f"ch{j}" for j in range(n)]
    header_line = None
    if before:
        j = before[-1]
        toks, num = info[j]
        if len(toks) == n and num == 0 or (len(toks) == n and j == nonblank_idx[0]):
            # A row of n text fields is the header; so is the file's first row even with
            # numeric names ("time,1,2,3"), which cannot be a data row after a header.
            header_line = j
            names = unique_names([t.strip().strip('"').strip() for t in toks])
        elif len(toks) == n and num >= 1:
            # Shaped like data but with a bad cell: reject, never skip it silently. (All
            # numeric: the sniffed data lines are the ones with a bad cell; name the first.)
            if num == n:
                j, toks = i0, info[i0][0]
            bad_j = next(c for c, t in enumerate(toks) if not _is_number(t, dec))
            raise fail(path, "non_numeric",
                       f"non-numeric value {show(toks[bad_j].strip())} in column {bad_j + 1} "
                       f"at line {j + 1}", field=f"column {bad_j + 1}",
                       value=toks[bad_j].strip(), line=j + 1, column=bad_j + 1)
    preamble = [lines[i].strip() for i in before if i != header_line]

    offset = sum(len(bl) + 1 for bl in byte_lines[:i0])
    body = data[offset:] if offset else data
    data_lines = _data_lines(path, body, delim, n, i0, i0, encoding)
    if n > MAX_CHANNELS and data_lines.size == 1:
        raise fail(path, "bad_shape", f"line {i0 + 1} holds the only row, of {n} values: a recording is "
                   f"one sample per line and one column per channel (at most {MAX_CHANNELS}); "
                   "is it a signal written as a row? transpose it", value=n, line=i0 + 1, fields=n)
    kw = dict(sep=r"\s+" if delim is None else delim, decimal=dec, header=None, names=names,
              index_col=False, engine="c", keep_default_na=False, na_values=[],
              skip_blank_lines=True, low_memory=False)
    df = _parse_csv(path, body, encoding, kw, notes)
    if len(df) == 0:
        raise fail(path, "no_rows", "no data rows after the header", value=0)
    line_of = data_lines if data_lines.size == len(df) else None

    parsed = Parsed(columns={})
    for j, name in enumerate(names):
        s = df.iloc[:, j]
        src = f"column {j + 1}" + (f" {name!r}" if header_line is not None else "")
        if s.dtype.kind in "iuf":
            col: Any = s.to_numpy(dtype=np.float64)
        else:
            col = _text_column(s, dec, line_of)
            if isinstance(col, str):  # mostly text: a label/timestamp column, not a channel
                parsed.skipped[name] = f"text column (first value {show(col)})"
                continue
        if name.strip().lower() == TIME_NAME:
            if isinstance(col, BadCells):
                raise bad_cells_error(path, name, col)
            parsed.time_s, parsed.time_field = col, name
            continue
        parsed.columns[name] = col
        parsed.sources[name] = src
    parsed.details = {"delimiter": "whitespace" if delim is None else delim, "decimal": dec,
                      "header": header_line is not None, "encoding": encoding,
                      "data_start_line": i0 + 1, "preamble": preamble[:20],
                      "n_file_columns": n}
    parsed.warnings = notes
    return parsed, names


def _numeric_cells(s, dec: str) -> tuple[np.ndarray, np.ndarray, Any]:
    """(values, bad-cell mask, stripped text) of a column pandas left as text."""
    import pandas as pd

    st = s.astype(str).str.strip()
    num = st.str.replace(",", ".", regex=False) if dec == "," else st
    values = pd.to_numeric(num, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
    bad = np.isnan(values) & ~st.str.lower().isin(_NAN_LITERALS).to_numpy()
    return values, bad, st


def _text_column(s, dec: str, line_of: np.ndarray | None) -> Any:
    """A column pandas left as text: numbers with a few bad cells, or a text column."""
    if s.dtype == bool:
        return str(s.iloc[0])
    values, bad, st = _numeric_cells(s, dec)
    if bad.mean() >= 0.5:
        return str(st.iloc[0])
    if not bad.any():  # only 'nan'/'inf' spellings pandas kept as text
        return values
    row = int(np.argmax(bad))
    return BadCells(value=str(st.iloc[row]), row=row,
                    line=None if line_of is None else int(line_of[row]), count=int(bad.sum()))


# ----------------------------------------------------------------------------------------
# Streaming: the head sniffed as a whole read would, then block by block into a spool
# ----------------------------------------------------------------------------------------

class _HashingReader(io.RawIOBase):
    """Hash and count every byte read from the file, so the text pass also gives the
    file's SHA-256 (of the compressed bytes for gzip, as the whole read's)."""

    def __init__(self, fh: Any):
        self.fh, self.sha, self.count = fh, hashlib.sha256(), 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        n = self.fh.readinto(b)
        if n:
            self.sha.update(memoryview(b)[:n])
            self.count += n
        return n


def open_text(ctx: OpenContext) -> tuple[Parsed, list[str]]:
    """The selected columns parsed block by block into the spool."""
    return _open_text(ctx, named_gz=False)


def open_text_gz(ctx: OpenContext) -> tuple[Parsed, list[str]]:
    """:func:`open_text` of a file named ``.gz``."""
    return _open_text(ctx, named_gz=True)


def _open_text(ctx: OpenContext, named_gz: bool) -> tuple[Parsed, list[str]]:
    path, opts = ctx.path, ctx.opts
    fh = open(path, "rb")
    ctx.resources.append(fh)
    hashed = _HashingReader(fh)
    gz = ctx.raw.pread(0, min(2, ctx.size)) == _GZIP_MAGIC
    notes = _gzip_notes(gz, named_gz)
    stream: Any = io.BufferedReader(hashed, buffer_size=1 << 20)
    if gz:
        stream = gzip.GzipFile(fileobj=stream, mode="rb")

    def read(n: int) -> bytes:
        try:
            return stream.read(n)
        except (EOFError, gzip.BadGzipFile, zlib.error) as e:
            raise _truncated_gzip(path, hashed.count, e) from e

    first = read(_SNIFF_BYTES + 3)
    if first[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise fail(path, "too_large", "UTF-16 text is not streamed; save it as UTF-8 or raise "
                   "large_file_bytes to read it whole", value="utf-16")
    if first[:3] == b"\xef\xbb\xbf":
        first = first[3:]
    if not first.strip():
        raise _empty_error(path, named_gz, len(first))
    while b"\n" not in first and len(first) >= _SNIFF_BYTES:   # a first line longer than the sniff
        more = read(TEXT_BLOCK_BYTES)
        if not more:
            break
        first += more
        if len(first) > _MAX_LINE_BYTES and b"\n" not in first:
            raise _long_line(path, 0)
    nl = first.find(b"\n")
    if nl >= _SNIFF_BYTES:   # a long first line: the sniff also sees the lines after it
        first += read(_SNIFF_BYTES)
    cut = len(first) if nl < 0 else max(_SNIFF_BYTES, min(len(first), nl + 1 + _SNIFF_BYTES))
    head, rest = first[:cut], first[cut:]
    more_data = bool(rest) or len(first) >= _SNIFF_BYTES
    if more_data and b"\n" in head:
        cut = head.rindex(b"\n") + 1
        head, rest = head[:cut], head[cut:] + rest
    # The whole read's own sniffing on the head: delimiter, decimal, header, data start,
    # which columns are numeric; bad cells and ragged rows in the head raise its errors.
    hp, names = _read_text(path, head, opts, named_gz=False)
    d = hp.details
    delim = None if d["delimiter"] == "whitespace" else d["delimiter"]
    dec, n_cols, i0, encoding = d["decimal"], d["n_file_columns"], d["data_start_line"] - 1, d["encoding"]
    lines = head.split(b"\n")
    selected = select_channels(path, hp, opts.channels)
    for name in selected:
        if isinstance(hp.columns[name], BadCells):
            raise bad_cells_error(path, name, hp.columns[name])
    want = list(selected) + ([hp.time_field] if hp.time_s is not None else [])
    col_of = {k: names.index(k) for k in want}
    kw = dict(sep=r"\s+" if delim is None else delim, decimal=dec, header=None, names=names,
              usecols=sorted(col_of.values()), index_col=False, engine="c",
              keep_default_na=False, na_values=[], skip_blank_lines=True, low_memory=False)
    spool = ctx.spool()
    offset = sum(len(bl) + 1 for bl in lines[:i0])
    buf = head[offset:] + rest
    line0, rows, eof = i0, 0, False   # line0: 0-based file line of buf's first line

    def parse(blk: bytes, line0: int) -> int:
        # the whole read's own steps on each block: ragged lines (counted in this block), parse
        data_lines = _data_lines(path, blk, delim, n_cols, line0, i0, encoding)
        df = _parse_csv(path, blk, encoding, kw, notes)
        line_of = data_lines if data_lines.size == len(df) else None
        for name in want:
            s = df[name]
            if s.dtype.kind in "iuf":
                x = s.to_numpy(dtype=np.float64)
            else:
                x, badc = _numeric_cells(s, dec)[:2] if s.dtype != bool else (None, np.ones(len(s), bool))
                if badc.any():
                    r = int(np.argmax(badc))
                    raise bad_cells_error(path, name, BadCells(
                        value=str(s.iloc[r]).strip(), row=rows + r,
                        line=None if line_of is None else int(line_of[r]), count=int(badc.sum())))
            spool.write(name, x)
        return len(df)

    while True:
        if not eof and len(buf) < TEXT_BLOCK_BYTES:
            more = read(TEXT_BLOCK_BYTES)
            eof = not more
            buf += more
            if not eof and len(buf) < TEXT_BLOCK_BYTES:
                continue
        if eof:
            blk, buf = buf, b""
        else:
            cut = buf.rfind(b"\n")
            if cut < 0:
                if len(buf) > _MAX_LINE_BYTES:
                    raise _long_line(path, line0)
                more = read(TEXT_BLOCK_BYTES)
                eof = not more
                buf += more
                continue
            blk, buf = buf[:cut + 1], buf[cut + 1:]
        if blk.strip():
            rows += parse(blk, line0)
        line0 += blk.count(b"\n")
        if eof:
            break
    while hashed.read(sources.READ_BLOCK_BYTES):   # bytes gzip did not need still count in the hash
        pass
    ctx.sha256 = hashed.sha.hexdigest()
    parsed = Parsed(columns={k: (spool.source(k) if k in selected else v)
                             for k, v in hp.columns.items()},
                    sources=hp.sources, units=hp.units, skipped=hp.skipped,
                    time_field=hp.time_field, details=d, warnings=hp.warnings + notes)
    parsed.details = {**d, "head_bytes_sniffed": len(head)}
    if hp.time_s is not None:
        parsed.time_s = spool.source(hp.time_field)
    if rows == 0:
        raise fail(path, "no_rows", "no data rows after the header", value=0)
    return parsed, selected


