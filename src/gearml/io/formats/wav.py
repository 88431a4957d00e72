"""WAV (RIFF/RIFX/RF64 ``WAVE``): PCM 8/16/24/32/64-bit or IEEE float 32/64, any channels.

Format: Microsoft/IBM RIFF WAVE (``fmt `` chunk: format tag 1 = PCM, 3 = IEEE float,
0xFFFE = WAVE_FORMAT_EXTENSIBLE with the tag in its sub-format GUID; ``data`` chunk of
interleaved frames; chunks padded to even sizes), EBU Tech 3306 for RF64 (``ds64`` chunk
holding the 64-bit sizes). The rate is the header's. Integer PCM is scaled to +-1 full
scale (unit ``full_scale``), so files of different bit depths compare directly.

Whole read: ``scipy.io.wavfile``. Streamed: the chunks are walked here and each channel is
a :class:`~gearml.io.sources.StridedSource` over the data chunk's frames, scaled as the
whole read scales.
"""

from __future__ import annotations

import io
import struct
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gearml.io.pipeline import Options, Parsed, select_channels
from gearml.io.errors import RecordingReadError, fail
from gearml.io.sources import OpenContext, StridedSource

__all__ = ["open_wav", "read_wav"]

#: Integer PCM -> +-1 full scale (24-bit arrives as int32 << 8, as scipy reads it).
_FULL_SCALE = {"u1": 128.0, "i1": 128.0, "i2": 2.0**15, "i3": 2.0**31, "i4": 2.0**31,
               "i8": 2.0**63}
#: (format tag, bits per sample) -> sample code of the streamed open.
_CODES = {(1, 8): "u1", (1, 16): "i2", (1, 24): "i3", (1, 32): "i4", (1, 64): "i8",
          (3, 32): "f4", (3, 64): "f8"}


def _full_scale(x: np.ndarray, code: str) -> np.ndarray:
    y = x.astype(np.float64)
    if code == "u1":  # 8-bit PCM is unsigned, centred on 128
        y -= 128.0
    y /= _FULL_SCALE[code]
    return y


def _rate_error(path: Path, rate: Any) -> RecordingReadError:
    return fail(path, "invalid_fs", f"WAV header sampling rate {rate!r} Hz", value=rate,
                field="fs_hz")


def _no_frames(path: Path) -> RecordingReadError:
    return fail(path, "empty_file", "WAV data chunk holds no frames (0 samples)", value=0)


def _add_channels(parsed: Parsed, n_ch: int, column: Callable[[int], Any], pcm: bool) -> None:
    for i in range(n_ch):
        parsed.columns[f"ch{i}"] = column(i)
        parsed.sources[f"ch{i}"] = f"wav channel {i}"
        if pcm:
            parsed.units[f"ch{i}"] = "full_scale"


def read_wav(path: Path, data: bytes, opts: Options) -> Parsed:
    """The whole file's bytes -> one channel per WAV channel, the header's rate."""
    from scipy.io import wavfile  # lazy, as for the other formats' libraries

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rate, x = wavfile.read(io.BytesIO(data))
        except Exception as e:  # scipy raises ValueError, struct.error, ... on bad headers
            raise fail(path, "corrupt", f"not a readable WAV file ({type(e).__name__}: {e})",
                       value=data[:4]) from e
    notes = [str(w.message) for w in caught]
    for msg in notes:
        if "EOF prematurely" in msg:  # scipy returns the partial data with a warning
            raise fail(path, "truncated", f"WAV data chunk is truncated: {msg}", value=len(data))
    if x.size == 0:   # a header and an empty data chunk: a recording that never started
        raise _no_frames(path)
    code = f"{x.dtype.kind}{x.dtype.itemsize}"
    if x.dtype.kind == "f":
        y = x.astype(np.float64)
    elif code in _FULL_SCALE:
        y = _full_scale(x, code)
    else:
        raise fail(path, "non_numeric", f"unsupported WAV sample type {x.dtype}",
                   value=str(x.dtype))
    y = y.reshape(len(y), -1)
    parsed = Parsed(columns={})
    _add_channels(parsed, y.shape[1], lambda i: y[:, i], pcm=x.dtype.kind != "f")
    if not (rate > 0):
        raise _rate_error(path, rate)
    parsed.fs_file_hz, parsed.fs_origin = float(rate), "wav header"
    parsed.details = {"wav_dtype": str(x.dtype), "full_scale_divisor": _FULL_SCALE.get(code)}
    parsed.warnings = notes
    return parsed


def open_wav(ctx: OpenContext) -> tuple[Parsed, list[str]]:
    """The chunks walked in place; each channel a strided view of the data chunk."""
    path, raw = ctx.path, ctx.raw

    def corrupt(why: str, value: Any = None) -> RecordingReadError:
        return fail(path, "corrupt", f"not a readable WAV file ({why})", value=value)

    if ctx.size < 12:
        raise corrupt(f"{ctx.size} bytes", ctx.size)
    riff = raw.pread(0, 12)
    if riff[:4] not in (b"RIFF", b"RIFX", b"RF64") or riff[8:12] != b"WAVE":
        raise corrupt(f"no RIFF/WAVE header: {riff[:4]!r}...{riff[8:12]!r}", riff[:4])
    end = ">" if riff[:4] == b"RIFX" else "<"
    pos, fmt, data, ds64_data = 12, None, None, None
    while pos + 8 <= ctx.size:
        cid, csize = struct.unpack(end + "4sI", raw.pread(pos, 8))
        if cid == b"ds64":   # RF64: the real (64-bit) sizes
            ds64_data = struct.unpack("<QQ", raw.pread(pos + 8, 16))[1]
        elif cid == b"fmt ":
            body = raw.pread(pos + 8, min(csize, 40, ctx.size - pos - 8))
            if len(body) < 16:
                raise corrupt(f"fmt chunk of {len(body)} bytes")
            tag, n_ch, rate, _, align, bits = struct.unpack(end + "HHIIHH", body[:16])
            if tag == 0xFFFE and len(body) >= 26:   # WAVE_FORMAT_EXTENSIBLE: sub-format GUID
                tag = struct.unpack(end + "H", body[24:26])[0]
            fmt = (tag, n_ch, rate, align, bits)
        elif cid == b"data":
            if fmt is None:
                raise corrupt("data chunk before the fmt chunk")
            if ds64_data is not None and csize == 0xFFFFFFFF:
                csize = ds64_data
            data = (pos + 8, csize)
            break
        pos += 8 + csize + (csize & 1)   # chunks are padded to even sizes
    if fmt is None or data is None:
        raise corrupt("no fmt or data chunk", None)
    tag, n_ch, rate, align, bits = fmt
    code = _CODES.get((tag, bits))
    if code is None or n_ch < 1 or align != n_ch * (bits // 8):
        raise fail(path, "non_numeric" if code is None and tag in (1, 3) else "corrupt",
                   f"unsupported WAV sample format: format tag {tag}, {bits} bits, {n_ch} channels, "
                   f"block align {align}", value=f"tag {tag}, {bits} bits")
    start, nbytes = data
    if start + nbytes > ctx.size:
        raise fail(path, "truncated", f"WAV data chunk is truncated: header says {nbytes} bytes, "
                   f"the file holds {ctx.size - start}", value=ctx.size)
    if not rate > 0:
        raise _rate_error(path, rate)
    n_frames = nbytes // align
    if n_frames == 0:
        raise _no_frames(path)
    int24 = code == "i3"
    dtype = np.dtype(end + ("i4" if int24 else code))
    pcm = code[0] != "f"
    size = bits // 8
    parsed = Parsed(columns={})
    _add_channels(parsed, n_ch, lambda i: StridedSource(
        raw, dtype, [(n_frames, start, align, i * size)],
        post=(lambda x: _full_scale(x, code)) if pcm else None, int24=int24), pcm=pcm)
    parsed.fs_file_hz, parsed.fs_origin = float(rate), "wav header"
    parsed.details = {"wav_dtype": str(np.dtype("i4" if int24 else code)), "wav_bits": bits,
                      "full_scale_divisor": _FULL_SCALE.get(code)}
    return parsed, select_channels(path, parsed, ctx.opts.channels)
