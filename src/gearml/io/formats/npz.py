"""NumPy ``.npz``: a zip archive of NPY members, each array a channel group.

Format: ``numpy.savez`` / ``savez_compressed`` (a zip, PKWARE APPNOTE, of ``<name>.npy``
members, stored or deflated). A scalar member named like a rate (``fs_hz``, ``fs``, ...)
gives the rate, a 1-D ``time_s`` member the time axis; every other numeric 1-D/2-D member
with >= 2 values is channels (``name`` or ``name_<i>``). Object members (pickles) are
skipped, never loaded.

Whole read: ``np.load``. Streamed: stored members are read in place (their NPY header,
then strided sources at the zip entry's data offset); deflated members are decompressed
once, block by block, and only the selected channels are spooled.
"""

from __future__ import annotations

import io
import struct
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from gearml.io.pipeline import TIME_NAME, Options, Parsed, is_real_numeric, select_channels
from gearml.io.errors import RecordingReadError, fail, show_list
from gearml.io.formats.arrays import named_arrays, rate_variable
from gearml.io.formats.npy import (
    NPY_MAGIC,
    ArrayLayout,
    check_layout_fits,
    layout_frames,
    read_npy_header,
)
from gearml.io import sources  # sources.READ_BLOCK_BYTES read at call time (a tunable)
from gearml.io.sources import OpenContext, Spool, StridedSource

__all__ = ["open_npz", "read_npz"]

#: NPY member headers are tiny; this much is read to parse one.
_HEADER_BYTES = 1 << 20


def _check_magic(path: Path, head: bytes) -> None:
    if head[:6] == NPY_MAGIC:
        raise fail(path, "corrupt", "file named .npz holds a single NPY array; rename it .npy",
                   value=head[:6])
    if head[:2] != b"PK":
        raise fail(path, "corrupt", "not an NPZ (zip) archive", value=head[:16])


def _no_arrays(path: Path) -> RecordingReadError:
    return fail(path, "no_rows", "NPZ archive holds no arrays", value=0)


def _unreadable(path: Path, key: str, e: Exception) -> RecordingReadError:
    return fail(path, "corrupt", f"array {key!r} unreadable ({type(e).__name__}: {e})",
                field=key, value=key)


def read_npz(path: Path, data: bytes, opts: Options) -> Parsed:
    """The whole archive's bytes -> channels, rate and time axis."""
    _check_magic(path, data)
    try:
        npz = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as e:
        raise fail(path, "corrupt", f"not a readable NPZ archive ({type(e).__name__}: {e})",
                   value=data[:4]) from e
    arrays: dict[str, Any] = {}
    skipped: dict[str, str] = {}
    with npz:
        for key in npz.files:
            try:
                arrays[key] = npz[key]
            except ValueError as e:
                if "pickle" not in str(e).lower():
                    raise fail(path, "corrupt", f"array {key!r}: {e}", field=key,
                               value=key) from e
                skipped[key] = "object array (needs pickle)"
            except Exception as e:  # zip CRC errors surface per member
                raise _unreadable(path, key, e) from e
    if not arrays and not skipped:
        raise _no_arrays(path)
    return named_arrays(path, arrays, opts, kind="NPZ array", single=False, skipped=skipped)


# ----------------------------------------------------------------------------------------
# Streaming: stored members in place, deflated ones spooled
# ----------------------------------------------------------------------------------------

def open_npz(ctx: OpenContext) -> tuple[Parsed, list[str]]:
    """The archive in place; the rules of :func:`read_npz` on the members' headers."""
    path = ctx.path
    head = ctx.raw.pread(0, min(ctx.size, 8))
    _check_magic(path, head)
    try:
        zf = zipfile.ZipFile(path)
    except Exception as e:
        raise fail(path, "corrupt", f"not a readable NPZ archive ({type(e).__name__}: {e})",
                   value=head[:4]) from e
    ctx.resources.append(zf)
    parsed = Parsed(columns={})
    members: dict[str, tuple[zipfile.ZipInfo, ArrayLayout, bool]] = {}   # info, layout, stored
    present = []
    for info in zf.infolist():
        key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
        present.append(key)
        try:
            if info.compress_type == zipfile.ZIP_STORED:
                # The member's data follow its local header (30 bytes + name + extra).
                local = ctx.raw.pread(info.header_offset, 30)
                name_len, extra_len = struct.unpack("<HH", local[26:30])
                start = info.header_offset + 30 + name_len + extra_len
                fh = io.BytesIO(ctx.raw.pread(start, min(_HEADER_BYTES, info.file_size)))
                shape, fortran, dtype = read_npy_header(path, fh, f"array {key!r}")
                lay = ArrayLayout(shape, fortran, dtype, start + fh.tell())
                check_layout_fits(path, lay, start + info.file_size, f"array {key!r}")
            else:   # compressed: offsets relative to its data, spooled if selected
                with zf.open(info) as fh:
                    shape, fortran, dtype = read_npy_header(path, fh, f"array {key!r}")
                lay = ArrayLayout(shape, fortran, dtype, 0)
        except RecordingReadError:
            raise
        except Exception as e:  # zip errors surface per member
            raise _unreadable(path, key, e) from e
        if dtype.hasobject:
            parsed.skipped[key] = "object array (needs pickle)"
            continue
        members[key] = (info, lay, info.compress_type == zipfile.ZIP_STORED)
    if not members and not parsed.skipped:
        raise _no_arrays(path)

    def load(key: str) -> np.ndarray:   # small members only (a rate)
        try:   # a member's CRC and local header are checked only when it is read
            with zf.open(members[key][0]) as fh:
                return np.lib.format.read_array(fh, allow_pickle=False)
        except Exception as e:
            raise _unreadable(path, key, e) from e

    used: set[str] = set()
    rate = rate_variable(path, members, lambda k: load(k) if int(np.prod(members[k][1].shape)) == 1
                         else None)
    if rate is not None:
        parsed.fs_file_hz, parsed.fs_origin = rate[1], f"NPZ array {rate[0]!r}"
        used.add(rate[0])
    pending: dict[str, tuple[str, int, int, int, int]] = {}   # channel -> member, frames
    time_key = next((k for k in members if k.lower() == TIME_NAME), None)
    for key, (info, lay, stored) in members.items():
        if key in used:
            continue
        sq = [d for d in lay.shape if d != 1]
        usable = is_real_numeric(lay.dtype) and len(sq) in (1, 2) and int(np.prod(lay.shape)) >= 2
        if key == time_key and usable and len(sq) == 1:
            parsed.time_field = key
            frames = layout_frames(path, lay, key)[0]
            if stored:
                parsed.time_s = StridedSource(ctx.raw, lay.dtype, [frames[2:]])
            else:
                pending[key] = (key, *frames[2:])
            continue
        if not usable:
            parsed.skipped.setdefault(key, f"ndarray {lay.dtype} shape {lay.shape}")
            continue
        for ch, desc, count, base, stride, fld in layout_frames(path, lay, key):
            parsed.sources[ch] = desc
            if stored:
                parsed.columns[ch] = StridedSource(ctx.raw, lay.dtype, [(count, base, stride, fld)])
            else:
                parsed.columns[ch] = None   # filled once selected
                pending[ch] = (key, count, base, stride, fld)
    if not parsed.columns:
        raise fail(path, "missing_variable", f"no numeric 1-D/2-D array with >= 2 values; "
                   f"arrays present: {show_list(present)}", value=None, available=present)
    parsed.details = {"npz_arrays": present}
    names = select_channels(path, parsed, ctx.opts.channels)
    todo = [c for c in names if c in pending] + ([time_key] if time_key in pending else [])
    by_member: dict[str, list[str]] = {}
    for ch in todo:
        by_member.setdefault(pending[ch][0], []).append(ch)
    spool = ctx.spool() if todo else None
    for key, chs in by_member.items():
        info, lay, _ = members[key]
        try:
            fh = zf.open(info)   # checks the member's local header against the directory
        except (zipfile.BadZipFile, zlib.error, EOFError, ValueError) as e:
            raise _unreadable(path, key, e) from e
        with fh:
            read_npy_header(path, fh, f"array {key!r}")
            _spool_elements(path, fh, lay, {ch: pending[ch][1:] for ch in chs}, spool, key)
        for ch in chs:
            if ch == time_key:
                parsed.time_s = spool.source(ch)
            else:
                parsed.columns[ch] = spool.source(ch)
    return parsed, names


def _spool_elements(path: Path, fh: Any, lay: ArrayLayout,
                    chans: dict[str, tuple[int, int, int, int]], spool: Spool, key: str) -> None:
    """Decompress a member's elements in blocks and spool the wanted channels' samples.
    ``chans``: channel -> (count, first byte, stride, field) relative to the data start."""
    size = lay.dtype.itemsize
    total = int(np.prod(lay.shape))
    per = max(1, sources.READ_BLOCK_BYTES // size)
    done = 0
    try:
        while done < total:
            k = min(per, total - done)
            buf = fh.read(k * size)
            if len(buf) < k * size:
                raise fail(path, "corrupt", f"array {key!r} ends after {done + len(buf) // size} "
                           f"of {total} values", field=key, value=done)
            x = np.frombuffer(buf, dtype=lay.dtype)
            for ch, (count, base, stride, fld) in chans.items():
                # elements of this channel: (base + j*stride + fld) / size for j < count
                first = base // size + fld // size
                step = stride // size
                j0 = max(0, -(-(done - first) // step))
                j1 = min(count, -(-(done + k - first) // step))
                if j1 > j0:
                    idx = first + np.arange(j0, j1) * step - done
                    spool.write(ch, x[idx])
            done += k
    except (zipfile.BadZipFile, zlib.error, EOFError) as e:
        raise _unreadable(path, key, e) from e
