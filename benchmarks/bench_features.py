"""Spectrogram images per second: batched engine vs a per-recording scipy.signal.spectrogram loop.

512 recordings of 2 s at 10 kHz (float64), each turned into a 128 x 128 float32 dB image
(Kaiser 256, beta 5, hop 128, 0 - 5 kHz, 80 dB dynamic range):

* batched -- :func:`gearml.features.spectral.spectrogram_image` on the whole (512, 20000)
  array with 2 worker threads (float32, one rfft per chunk of 16 recordings, frames and
  scaling of ``scipy.signal.ShortTimeFFT``);
* naive -- a Python loop over recordings: ``scipy.signal.spectrogram`` (same window, frames
  and overlap) then the same area-averaging grid as dense matrices, float64, one thread;
* ShortTimeFFT.stft -- for reference, scipy's own batched ``ShortTimeFFT.stft`` (frame loop in
  Python, complex128) on chunks of 16, followed by the same dense resize.

The contenders are timed interleaved, best of ``--reps`` (5) each, in the same process; the images are compared (max |difference| in dB).
Targets: >= 500 images/s batched and >= 3x the naive loop.

    .venv/bin/python benchmarks/bench_features.py [--n 512] [--workers 2] [--reps 5]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time

import numpy as np
from scipy import signal as sg

from gearml.features.spectral import _frame_range, _image_grid, kaiser_stft, spectrogram_image

FS = 10_000.0
N_SAMPLES = 20_000
N_FREQ = N_TIME = 128
DYN_DB = 80.0


def recordings(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(N_SAMPLES) / FS
    rpm = rng.uniform(100, 500, size=(n, 1))
    theta = 2 * np.pi * rpm / 60 * t
    return np.sin(19 * theta) + 0.3 * np.sin(38 * theta) + 0.1 * rng.standard_normal((n, N_SAMPLES))


def dense_weights():
    """The image grid of spectrogram_image as dense matrices.

    Returns ``(sft, A_f, W_t)``: ``A_f`` (rows x bins) area-averages power bins onto image rows,
    ``W_t`` (columns x frames) frames onto image columns.
    """
    sft = kaiser_stft(FS)
    p0, p1 = _frame_range(sft, N_SAMPLES, "interior")
    (it, wt), (k_lo, k_hi, i_f, w_f), _ = _image_grid(sft, N_SAMPLES, p0, p1, 0.0, FS / 2, N_FREQ, N_TIME)
    Wt = np.zeros((N_TIME, p1 - p0))
    np.add.at(Wt, (np.repeat(np.arange(N_TIME), it.shape[1]), it.ravel()), wt.ravel())
    Af = np.zeros((N_FREQ, sft.f_pts))
    np.add.at(Af, (np.repeat(np.arange(N_FREQ), i_f.shape[1]), (i_f + k_lo).ravel()), w_f.ravel())
    Af[:, 1:-1] /= 4.0  # w_f folds in the x4 of onesided2X on |Z|^2 (all bins but DC, Nyquist)
    return sft, Af, Wt


def db_image(P):
    img = 10 * np.log10(np.maximum(P, 1e-30))
    return np.maximum(img, img.max() - DYN_DB).astype(np.float32)


def naive(X, Af, Wt):
    """scipy 'spectrum' power doubles non-edge bins once (x2); |Z|^2 of onesided2X is x4."""
    Wf = Af.copy()
    Wf[:, 1:-1] *= 2.0
    win = sg.windows.kaiser(256, 5.0, sym=False)
    out = np.empty((X.shape[0], N_FREQ, N_TIME), np.float32)
    for i, x in enumerate(X):
        _, _, S = sg.spectrogram(x, FS, window=win, nperseg=256, noverlap=128, detrend=False,
                                 scaling="spectrum", mode="psd")
        out[i] = db_image(Wf @ S @ Wt.T)
    return out


def naive_spectrogram_only(X):
    win = sg.windows.kaiser(256, 5.0, sym=False)
    for x in X:
        sg.spectrogram(x, FS, window=win, nperseg=256, noverlap=128, detrend=False,
                       scaling="spectrum", mode="psd")


def via_shorttimefft(X, sft, Af, Wt, chunk=16):
    p0, p1 = _frame_range(sft, N_SAMPLES, "interior")
    out = np.empty((X.shape[0], N_FREQ, N_TIME), np.float32)
    for s in range(0, X.shape[0], chunk):
        Z = sft.stft(X[s : s + chunk], p0, p1)  # (chunk, bins, frames), onesided2X magnitude
        P = Z.real**2 + Z.imag**2
        for j, Pj in enumerate(P):
            out[s + j] = db_image(Af @ Pj @ Wt.T)
    return out


def best_of(fn, reps=3):
    best, res = float("inf"), None
    for _ in range(reps):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, res


def blas_single_thread():
    """Tiny per-recording GEMMs are slower with a BLAS thread pool; keep the baseline fair."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=512)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    X = recordings(args.n)
    sft, Af, Wt = dense_weights()
    spectrogram_image(X[:32], FS, workers=args.workers)  # warm-up (imports, caches, threads)
    print(f"{args.n} recordings x {N_SAMPLES} samples at {FS:g} Hz -> {N_FREQ}x{N_TIME} dB images; "
          f"cpus={os.cpu_count()}, load={os.getloadavg()[0]:.2f}")
    batched = lambda w: spectrogram_image(X, FS, n_freq=N_FREQ, n_time=N_TIME,  # noqa: E731
                                          dynamic_range_db=DYN_DB, workers=w)
    # interleave the contenders and keep each one's best of `reps`, so that load from other
    # processes on a shared machine hits both alike
    t_b = t_n = t_1 = t_o = float("inf")
    with blas_single_thread():
        for _ in range(args.reps):
            dt, img_b = best_of(lambda: batched(args.workers), reps=1)
            t_b = min(t_b, dt)
            dt, img_n = best_of(lambda: naive(X, Af, Wt), reps=1)
            t_n = min(t_n, dt)
            t_1 = min(t_1, best_of(lambda: batched(1), reps=1)[0])
            t_o = min(t_o, best_of(lambda: naive_spectrogram_only(X), reps=1)[0])
        t_s, img_s = best_of(lambda: via_shorttimefft(X, sft, Af, Wt), reps=1)
    diff = float(np.max(np.abs(img_b - img_n)))
    diff_s = float(np.max(np.abs(img_s - img_n)))
    rb, rn, rs, ro = args.n / t_b, args.n / t_n, args.n / t_s, args.n / t_o
    print(f"batched spectrogram_image ({args.workers} threads): {t_b * 1e3:8.1f} ms  {rb:8.0f} images/s")
    print(f"naive scipy.signal.spectrogram loop (1 thread):   {t_n * 1e3:8.1f} ms  {rn:8.0f} images/s")
    print(f"  of which scipy.signal.spectrogram calls alone:  {t_o * 1e3:8.1f} ms  {ro:8.0f} spectrograms/s")
    print(f"ShortTimeFFT.stft, chunks of 16 (1 thread):       {t_s * 1e3:8.1f} ms  {rs:8.0f} images/s")
    print(f"batched spectrogram_image (1 thread):             {t_1 * 1e3:8.1f} ms  {args.n / t_1:8.0f} images/s")
    print(f"speed-up batched / naive: {rb / rn:.2f}x   (targets: >= 500 images/s, >= 3x); "
          f"batched images / bare scipy spectrograms: {rb / ro:.2f}x")
    print(f"max |batched - naive| = {diff:.2e} dB, max |ShortTimeFFT - naive| = {diff_s:.2e} dB")
    print(f"RESULT batched_images_per_s={rb:.0f} naive_images_per_s={rn:.0f} speedup={rb / rn:.2f} "
          f"batched_1thread_images_per_s={args.n / t_1:.0f} naive_spectrogram_only_per_s={ro:.0f} "
          f"speedup_vs_bare_spectrogram={rb / ro:.2f} shorttimefft_images_per_s={rs:.0f} load_1min={os.getloadavg()[0]:.2f} max_abs_diff_db={diff:.2e} n={args.n} workers={args.workers}")


if __name__ == "__main__":
    main()
