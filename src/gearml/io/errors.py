"""The one error every recording reader raises, its reason codes, and message helpers.

A batch caller catches :class:`RecordingReadError` alone, reports it and skips the file.
Its ``reason`` is a short code (a key of :data:`REASONS`); its message names the file, the
field (channel, column, variable, group) and the offending value. Whole-file reads
(:mod:`gearml.io.readers`) and streamed opens (:mod:`gearml.io.streaming`) raise the same
codes with the same messages for the same problem, because both build them here.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np

__all__ = ["REASONS", "RecordingReadError", "fail", "permission_error", "show", "show_float",
           "show_list", "unexpected_error"]

#: Reason codes carried by :attr:`RecordingReadError.reason`, with what each means.
REASONS: dict[str, str] = {
    "missing_path": "the file or folder does not exist",
    "not_a_file": "the path exists but is not a regular file (folder, FIFO, device)",
    "empty_folder": "a folder, glob or list names no files",
    "unknown_extension": "the file name's extension has no reader",
    "permission": "the operating system refused to open or list it",
    "io_error": "another operating-system error while reading",
    "changed_while_reading": "size, mtime or inode changed while the file was read",
    "too_large": "larger than max_bytes (or out of memory)",
    "empty_file": "zero bytes, only whitespace after decompression, or a WAV with no frames",
    "no_rows": "a header or variables but no samples",
    "truncated_gzip": "the gzip stream ends early or fails its CRC",
    "truncated": "a WAV data chunk shorter than its header says",
    "corrupt": "the container cannot be parsed by its library",
    "mat_v73": "MATLAB v7.3 (HDF5) file; save with -v7 or convert",
    "missing_variable": "the requested (or any usable) MAT/NPZ/TDMS variable is absent",
    "ambiguous_variable": "two MAT variables tie for largest; name one with mat_variable",
    "unknown_group": "the requested TDMS group is absent",
    "ambiguous_group": "several TDMS groups hold data; name one with tdms_group",
    "bad_shape": "an array that is not 1-D or 2-D, or a text file whose only row is a signal",
    "non_numeric": "a cell, column or array that is not a real number",
    "ragged": "rows (or channels) of different lengths",
    "non_finite": "a NaN or +-Inf sample",
    "constant": "a zero-variance channel (dead sensor, unplugged cable)",
    "too_short": "fewer samples than min_samples",
    "unknown_channel": "a requested channel name is not in the file",
    "channel_count": "a channel index out of range, or no axis that can be channels",
    "missing_fs": "require_fs=True and neither the file nor fs_hz gives a rate",
    "invalid_fs": "the file states a sampling rate that is not finite and positive",
    "fs_mismatch": "the file's rate and fs_hz differ by more than FS_TOLERANCE",
    "non_uniform_time": "a time_s column/array that is not evenly spaced",
    "unexpected": "an unforeseen exception inside a reader (a bug: please report)",
}


class RecordingReadError(ValueError):
    """A recording could not be read; the one exception type the readers raise.

    Attributes:
        path: the file (or folder/glob for top-level problems).
        reason: short machine-friendly code, a key of :data:`REASONS`.
        field: the channel, column, variable or group concerned, or ``None``.
        value: the offending value (a cell's text, a sample, a rate), or ``None``.
        details: structured extras (``line``, ``row``, ``index``, ``available``, ...).
        detail: the message without the path prefix.
    """

    def __init__(self, path: Any, reason: str, message: str, *, field: str | None = None,
                 value: Any = None, details: dict | None = None) -> None:
        self.path = Path(path) if isinstance(path, (str, os.PathLike)) else path
        self.reason = reason
        self.field = field
        self.value = _plain(value)
        self.details = dict(details or {})
        self.detail = message
        super().__init__(f"{self.path}: {message} [{reason}]")

    def __reduce__(self):
        # Exceptions pickle as cls(*args) by default, which this __init__ cannot take;
        # batch runners (multiprocessing, dask) ship errors between processes.
        return (_rebuild_error, (self.path, self.reason, self.detail, self.field,
                                 self.value, self.details))


def _rebuild_error(path, reason, message, field, value, details) -> RecordingReadError:
    return RecordingReadError(path, reason, message, field=field, value=value, details=details)


def _plain(v: Any) -> Any:
    """Numpy scalars -> Python scalars, so errors pickle and print plainly."""
    return v.item() if isinstance(v, np.generic) else v


def show(v: Any, limit: int = 60) -> str:
    """A value as it appears in a message: its repr, cut to ``limit`` characters."""
    s = repr(_plain(v))
    return s if len(s) <= limit else s[: limit - 3] + "..."


def show_float(x: Any) -> str:
    """A sample or rate as plain Python repr (not ``np.float64(...)``)."""
    return repr(float(x))


def show_list(names: Iterable[Any], limit: int = 20) -> str:
    """Names as ``['a', 'b', ...] (n)`` for "available: ..." parts of messages."""
    names = [str(n) for n in names]
    shown = ", ".join(repr(n) for n in names[:limit])
    return f"[{shown}{', ...' if len(names) > limit else ''}] ({len(names)})"


def fail(path: Any, reason: str, message: str, *, field: str | None = None,
         value: Any = None, **details: Any) -> RecordingReadError:
    """Build (not raise) the error, so call sites read ``raise fail(...)``.

    The offending value is appended when the message does not already show it: the
    promise to callers is that every message names the file, the field and the value.
    """
    if value is not None:
        shown = show(value)
        if shown not in message and str(_plain(value)) not in message:
            message = f"{message} (value {shown})"
    return RecordingReadError(path, reason, message, field=field, value=value, details=details)


def permission_error(path: Any, e: PermissionError) -> RecordingReadError:
    """The operating system refused to stat, open or read ``path``."""
    return fail(path, "permission", f"permission denied reading {str(path)!r} ({e.strerror})",
                value=str(path))


def unexpected_error(path: Any, e: Exception) -> RecordingReadError:
    """An exception no check foresaw (a reader bug), wrapped so one odd file cannot end a
    batch; raise it ``from e`` to keep the cause attached."""
    return fail(path, "unexpected", f"unexpected {type(e).__name__}: {e}", value=type(e).__name__)
