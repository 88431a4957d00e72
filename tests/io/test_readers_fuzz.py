"""Property tests of the readers (hypothesis): whatever the bytes, every outcome is a
recording or a named reason -- never ``unexpected`` (a reader bug), whole read or streamed.

Inputs: random bytes under every supported extension; valid files of every format cut
short at any byte or with any byte changed; NPY arrays of any shape and dtype; delimited
text of any delimiter, decimal mark, header, cell and row length; WAV headers with any
field values. Bounded (``max_examples``, ``deadline``) so they run in the normal suite;
``HYPOTHESIS_PROFILE=fuzz`` (tests/io/conftest.py) runs thousands.
"""

from __future__ import annotations

import gzip
import io
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gearml.io.errors import REASONS, RecordingReadError
from gearml.io.readers import SUPPORTED_EXTENSIONS, read_recording
from gearml.io.streaming import open_recording

_TMP = tempfile.TemporaryDirectory(prefix="gearml-fuzz-")   # one folder; files overwritten per example


def _outcome(name: str, data: bytes, **kw) -> None:
    """Write ``data`` as ``name``; read it whole and streamed: a recording, or a
    RecordingReadError with a known reason other than unexpected, naming the file."""
    path = Path(_TMP.name) / name
    path.write_bytes(data)
    for read in (read_recording, open_recording):
        try:
            rec = read(path, min_samples=1, **kw)
        except RecordingReadError as e:
            assert e.reason in REASONS and e.reason != "unexpected", f"{read.__name__}: {e!r}"
            assert path.name in str(e)
            continue
        if read is open_recording:
            with rec:   # every streamed channel is readable to its end
                for ch in rec.channels.values():
                    assert np.isfinite(ch[0:len(ch)]).all()
        else:
            assert all(np.isfinite(x).all() for x in rec.channels.values())


def _valid_files() -> dict[str, bytes]:
    """One small valid file per format (two channels of 300 samples at 1 kHz)."""
    from scipy.io import savemat, wavfile

    rng = np.random.default_rng(0)
    x = rng.standard_normal((300, 2))
    out = {}
    text = "a,b\n" + "".join(f"{float(u)!r},{float(v)!r}\n" for u, v in x)
    out["rec.csv"] = text.encode()
    out["rec.csv.gz"] = gzip.compress(text.encode())
    out["rec.tsv"] = text.replace(",", "\t").encode()
    for name, arr in (("i16.wav", (x * 8000).astype(np.int16)), ("f32.wav", x.astype(np.float32))):
        b = io.BytesIO()
        wavfile.write(b, 1000, arr)
        out[name] = b.getvalue()
    b = io.BytesIO()
    savemat(b, {"x": x, "fs": 1000.0})
    out["rec.mat"] = b.getvalue()
    b = io.BytesIO()
    np.save(b, x)
    out["rec.npy"] = b.getvalue()
    b = io.BytesIO()
    np.savez(b, accel=x[:, 0], tach=x[:, 1], fs_hz=1000.0)
    out["rec.npz"] = b.getvalue()
    import pandas as pd
    b = io.BytesIO()
    pd.DataFrame(x, columns=["a", "b"]).to_parquet(b)
    out["rec.parquet"] = b.getvalue()
    from nptdms import ChannelObject, TdmsWriter
    b = io.BytesIO()
    with TdmsWriter(b) as w:
        w.write_segment([ChannelObject("g", c, x[:, i], properties={"wf_increment": 1e-3})
                         for i, c in enumerate("ab")])
    out["rec.tdms"] = b.getvalue()
    return out


VALID = _valid_files()


def test_the_valid_files_read():
    """The seeds of the mutation tests are good files (else the tests below prove little)."""
    for name, data in VALID.items():
        path = Path(_TMP.name) / name
        path.write_bytes(data)
        assert read_recording(path).n_samples == 300, name


# examples: what the fuzz profile found (each was an ``unexpected`` before its fix)
@given(ext=st.sampled_from(SUPPORTED_EXTENSIONS), data=st.binary(max_size=4096))
@example(ext=".csv", data=b"\xef\xbb\xbf")            # only a UTF-8 byte-order mark
@example(ext=".csv.gz", data=b"\x1c")                   # a character only str.strip() calls blank
def test_random_bytes_get_a_named_reason(ext, data):
    _outcome("random" + ext, data)


@given(name=st.sampled_from(sorted(VALID)), cut=st.floats(0, 1))
def test_a_file_cut_short_anywhere_gets_a_named_reason(name, cut):
    data = VALID[name]
    _outcome("cut_" + name, data[: int(cut * len(data))])


@given(name=st.sampled_from(sorted(VALID)), where=st.floats(0, 1), byte=st.integers(0, 255))
@example(name="rec.parquet", where=0.73828125, byte=2)   # a damaged page, found when streamed
@example(name="rec.npz", where=0.9895330227869992, byte=0)   # the rate member's CRC, streamed
@example(name="rec.npz", where=0.9375, byte=0)           # its local header's name, streamed
def test_a_changed_byte_anywhere_gets_a_named_reason(name, where, byte):
    data = bytearray(VALID[name])
    data[min(int(where * len(data)), len(data) - 1)] = byte
    _outcome("flip_" + name, bytes(data))


_DTYPES = st.one_of(hnp.scalar_dtypes(), hnp.byte_string_dtypes(), hnp.unicode_string_dtypes(),
                    st.just(np.dtype([("a", "<f8"), ("b", "<i2")])),
                    st.just(np.dtype([("a", "<f4", (2,)), ("s", "S3")])))


@given(arr=hnp.arrays(_DTYPES, hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=6)),
       fortran=st.booleans())
def test_npy_of_any_shape_and_dtype_gets_a_named_reason(arr, fortran):
    b = io.BytesIO()
    np.save(b, np.asfortranarray(arr) if fortran else arr)
    _outcome("any.npy", b.getvalue())


_CELLS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10**6, 10**6).map(str),
                   st.sampled_from(["", "nan", "-inf", "abc", '"1.5"', "1,5", "1e400", "--", " "]),
                   st.text(st.characters(codec="utf-8", exclude_characters="\r\n\x00"), max_size=6))


@given(rows=st.lists(st.lists(_CELLS, min_size=1, max_size=5), min_size=0, max_size=30),
       sep=st.sampled_from([",", ";", "\t", " ", "  "]),
       header=st.one_of(st.none(), st.lists(st.sampled_from(["a", "time_s", "b", "1", "Ä"]),
                                            min_size=1, max_size=5)),
       ext=st.sampled_from([".csv", ".txt", ".tsv", ".csv.gz"]), crlf=st.booleans())
@example(rows=[["0.0"], ["0.0", "0.0", "0.0"], ["0.0", "", "0.0"], ["0.0"]], sep=",", header=None,
         ext=".csv", crlf=False)                         # an all-numeric line before the sniffed start
def test_delimited_text_of_any_shape_gets_a_named_reason(rows, sep, header, ext, crlf):
    lines = ([sep.join(header)] if header else []) + [sep.join(r) for r in rows]
    text = ("\r\n" if crlf else "\n").join(lines).encode("utf-8")
    _outcome("any" + ext, gzip.compress(text) if ext.endswith(".gz") else text)


@given(tag=st.sampled_from([1, 3, 0xFFFE, 2, 0]), n_ch=st.integers(0, 70),
       rate=st.integers(0, 2**32 - 1), bits=st.sampled_from([0, 8, 12, 16, 24, 32, 64]),
       align=st.integers(0, 600), n_bytes=st.integers(0, 2000), declared=st.integers(0, 2**32 - 1),
       rifx=st.booleans())
def test_wav_headers_with_any_fields_get_a_named_reason(tag, n_ch, rate, bits, align, n_bytes,
                                                        declared, rifx):
    end = ">" if rifx else "<"
    fmt = struct.pack(end + "HHIIHH", tag, n_ch, rate, rate * max(align, 1) % 2**32, align, bits)
    body = b"WAVE" + b"fmt " + struct.pack(end + "I", len(fmt)) + fmt
    body += b"data" + struct.pack(end + "I", declared if declared % 3 else n_bytes) + bytes(n_bytes)
    _outcome("any.wav", (b"RIFX" if rifx else b"RIFF") + struct.pack(end + "I", len(body)) + body)


@pytest.mark.parametrize("name", ["h.csv", "h.csv.gz"])
def test_a_header_only_or_blank_text_is_named(name):
    for text in (b"a,b\n", b"\n\n  \n", b"a;b\r\n"):
        _outcome(name, gzip.compress(text) if name.endswith(".gz") else text)
