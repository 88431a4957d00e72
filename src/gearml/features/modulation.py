r"""A learned matched-subspace detector for a tooth fault: the modulation of the unit's mesh waveform.

Why a subspace, and which one
-----------------------------
A local tooth fault modulates the meshing vibration in amplitude and phase while the damaged
tooth is in contact (McFadden 1987, "Examination of a technique for the early detection of
failure in gears by signal processing of the time domain average of the meshing vibration",
*Mech. Syst. Signal Process.* 1(2) 173-183). So the change a pit makes to a unit's TSA is
close to ``a(u) h(u) + φ(u) h'(u)``: ``h`` the unit's own mesh waveform (the mesh-periodic
part of its healthy baseline TSA, which carries that unit's transfer path and operating
point), ``h'`` its derivative, and ``a``, ``φ`` amplitude and phase modulation functions
confined to the time the tooth is in mesh. Here ``u`` is the pinion angle in mesh periods
from the tach mark (tooth ``k`` engages at ``u = k``, the convention of
:mod:`gearml.features.localization`), and ``a``, ``φ`` are spanned by :data:`N_BUMPS`
Gaussian bumps of width :data:`BUMP_WIDTH_MESH_PERIODS` at :data:`BUMP_CENTRES_MESH_PERIODS`
after the engagement (the tooth is in contact for the contact ratio, 1.65 mesh periods on
``seed_19_48``): 2 x 8 = 16 *modulation coefficients* (:func:`modulation_basis`).

Measured on the ``fleet`` design (``benchmarks/modulation_signatures.py``: noiseless
signatures of 640 pitted test recordings, whitened as the baseline difference): these 16
templates, built from the noisy 3-recording baseline, hold a median 0.84 of the signature's
energy (real coefficients). But a detector spread over 16 dimensions pays for the noise in
all 16; the modulation coefficients of real pits are far from arbitrary: normalised to unit
length, those of 1,000 training recordings (>= 20 dB, moderate and worse) put 0.55 + 0.21 of
their variance in 2 directions, which still hold a median 0.66 of a held-out signature. Those directions are *learned* (:meth:`ModulationSubspace.fit`: the leading
right singular vectors of the stacked unit-norm coefficient vectors of training units'
pitted recordings at their labelled tooth), and the detector is the matched subspace
detector in them (Scharf & Friedlander 1994, "Matched subspace detectors", *IEEE Trans.
Signal Process.* 42(8) 2146-2157): for every tooth ``k``, the energy of the whitened
difference ``w`` projected on the span of that tooth's ``p`` learned templates,

    ``E_k = w^T P_k w``,  ``2 E_k ~ χ²_p`` for a healthy recording,

reported as the z-score ``(2 E_k - p) / sqrt(2 p)`` (:func:`modulation_tooth_z`), the largest
over the teeth naming the tooth.

The subspace detector is blind to the sign of the modulation, but a pit's is not arbitrary: a
pit only lowers the stiffness, and the training vectors' mean (each at unit length) keeps a
resultant length of about 0.45 (``demo_units`` at 20 dB; 0 for directions with no preferred
sign). So the subspace also keeps that mean direction ``mu``
(:attr:`ModulationSubspace.mean_direction`), and the one-sided matched filter on it,

    ``T_k = sqrt(2) <w, s_k> / ||s_k||``,  ``s_k = B_k mu``,  ``T_k ~ N(0, 1)`` healthy,

is a second statistic (:func:`modulation_tooth_mf`, ``rel_mf_z_max`` the largest over the
teeth): a known-sign linear detector pays for one dimension and no square, where the energy
detector pays for ``p`` and the square of the noise, so it wins on the small pits where the
signature is weak (measured on ``demo_units`` at 20 dB, folds of whole units, each statistic
alone: AUROC 0.876 against 0.846 for the 2-direction energy; slight pits 0.660 / 0.659,
moderate 0.892 / 0.810). Everything is in the whitened domain of
:func:`gearml.features.baseline.whitened_difference` (order ``j`` divided by the healthy
spread's ``sqrt(N_j)``; real and imaginary parts of each order of unit complex power are
the real coordinates, each of variance 1/2).

*Cold*: the same templates need no baseline where the gear is perfect. A healthy perfect
gear's TSA is mesh-periodic, so its non-mesh orders hold only noise, and the recording's own
mesh orders are its mesh waveform ``h``: :func:`cold_modulation_statistics` runs both
statistics (``tsa_mod_z_max``, ``tsa_mf_z_max``) on the recording's TSA residual
(:func:`gearml.features.tsa.residual_spectrum`: non-mesh orders over the revolution-to-
revolution noise left in each), the templates cut to those orders, with the learned subspace:
fitted on the baseline-relative coefficients in a baseline-relative model, and on the training
recordings' own residuals (:func:`cold_modulation_coefficients`) in a cold one, which then needs
no baseline at all. Measured on ``demo_units`` at 20 dB (40 units, folds
of whole units, each statistic alone): AUROC 0.962 for the cold matched filter and 0.952 for
the cold subspace energy, against 0.953 for the cold transfer-weighted sector energy
``tsa_sector_band_z_max`` (slight pits 0.861 / 0.821 / 0.822). Like every cold statistic here it
calls a real gear's own pitch and profile deviations a fault (issue #14); with the unit's
baseline the ``rel_`` statistics do not.

Conventions: ``w`` and ``noise`` are that module's orders 1 .. k-1; the angle grid has
``n = 2k`` samples a revolution; ``h`` keeps only the baseline spectrum's mesh orders
``m Z < k`` (the part a tooth modulates; the shaft orders of a 3-recording mean are mostly
noise, and a template made of the baseline's noise would correlate with the difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearml.common.checks import positive_int, require
from gearml.features.baseline import whitened_difference
from gearml.features.tsa import residual_spectrum, white_orders

__all__ = ["BUMP_CENTRES_MESH_PERIODS", "BUMP_WIDTH_MESH_PERIODS", "COLD_MODULATION_KEYS", "MODULATION_KEYS", "N_BUMPS",
           "ModulationSubspace", "modulation_basis", "modulation_coefficients", "modulation_functions",
           "cold_modulation_coefficients", "cold_modulation_statistics", "mean_modulation_functions",
           "modulation_columns", "modulation_statistics",
           "modulation_tooth_mf", "modulation_tooth_z"]

#: Gaussian bumps spanning the modulation functions a(u), φ(u): their number, centres (mesh
#: periods after the tooth's engagement) and standard deviation (mesh periods)
N_BUMPS = 8
BUMP_CENTRES_MESH_PERIODS = tuple(float(c) for c in np.linspace(0.0, 2.0, N_BUMPS))
BUMP_WIDTH_MESH_PERIODS = 0.25
#: keys of :func:`modulation_statistics`
COLD_MODULATION_KEYS = ("tsa_mod_z_max", "tsa_mod_tooth", "tsa_mf_z_max", "tsa_mf_tooth")
MODULATION_KEYS = ("rel_mod_z_max", "rel_mod_tooth", "rel_mf_z_max", "rel_mf_tooth", *COLD_MODULATION_KEYS)


def _mesh_waveform(spectrum: np.ndarray, k: int, teeth: int) -> tuple[np.ndarray, np.ndarray]:
    """``(h, dh/du)`` on ``n = 2k`` angles: the mesh orders ``m Z < k`` of ``spectrum``
    (rfft-layout / samples a revolution) and the derivative per mesh period."""
    n = 2 * k
    H = np.zeros(k + 1, complex)
    m = min(k, spectrum.size)
    orders = np.arange(m)
    keep = (orders % teeth == 0) & (orders > 0)
    H[:m][keep] = spectrum[:m][keep]
    o = np.arange(k + 1)
    h = np.fft.irfft(H, n=n) * n
    # d/du = d/dθ * (2π / Z): u in mesh periods, θ in radians
    dh = np.fft.irfft(1j * o * H, n=n) * n * (2.0 * np.pi / teeth)
    return h, dh


def modulation_basis(baseline_spectrum, noise, teeth: int, teeth_to_build=None) -> np.ndarray:
    """``(len(teeth_to_build), 2 (k-1), 2 N_BUMPS)`` real, whitened templates: for tooth ``t``,
    column ``2 l`` is ``h(u) b_l(u - t)`` and ``2 l + 1`` is ``h'(u) b_l(u - t)`` (module
    docstring), taken to orders 1 .. k-1 (``k - 1 = noise.size``), divided by
    ``sqrt(noise)`` and stacked ``[real; imag]``.

    ``baseline_spectrum``: the unit's baseline mean TSA spectrum
    (:attr:`gearml.features.baseline.TSABaseline.spectrum`); ``noise``: the healthy spread
    ``N_j`` of orders 1 .. k-1 (:attr:`gearml.features.baseline.WhitenedDifference.noise`);
    ``teeth_to_build``: tooth indices (all ``teeth`` if None).
    """
    z = positive_int("", "teeth", teeth, 2)
    noise = np.asarray(noise, float)
    require(noise.ndim == 1 and noise.size >= 2 and np.all(noise > 0), "", "noise", noise.shape,
            "must be a 1-D array of positive noise powers (orders 1 .. k-1)")
    k = noise.size + 1
    n = 2 * k
    h, dh = _mesh_waveform(np.asarray(baseline_spectrum, complex), k, z)
    u = np.arange(n) * z / n
    which = np.arange(z) if teeth_to_build is None else np.asarray(teeth_to_build, int).reshape(-1)
    centres = np.asarray(BUMP_CENTRES_MESH_PERIODS)
    # position after each tooth's engagement, wrapped to [-Z/2, Z/2): bumps never wrap round
    rel = (u[None, :] - which[:, None] + z / 2.0) % z - z / 2.0                      # (T, n)
    bumps = np.exp(-0.5 * ((rel[:, None, :] - centres[None, :, None]) / BUMP_WIDTH_MESH_PERIODS) ** 2)
    waves = np.stack([bumps * h, bumps * dh], axis=2).reshape(which.size, 2 * centres.size, n)
    spec = np.fft.rfft(waves, axis=-1)[..., 1:k] / n / np.sqrt(noise)               # (T, 2L, k-1)
    return np.concatenate([spec.real, spec.imag], axis=-1).transpose(0, 2, 1)


def _stack(white) -> np.ndarray:
    w = np.asarray(white, complex)
    return np.concatenate([w.real, w.imag])


def modulation_coefficients(white, basis_of_tooth: np.ndarray) -> np.ndarray:
    """The least-squares modulation coefficients (``2 N_BUMPS``) of the whitened difference
    ``white`` (complex, orders 1 .. k-1) in one tooth's templates (``basis_of_tooth``: one
    slice of :func:`modulation_basis`)."""
    c, *_ = np.linalg.lstsq(basis_of_tooth, _stack(white), rcond=None)
    return c


@dataclass(frozen=True)
class ModulationSubspace:
    """The learned directions of the modulation coefficients (module docstring).

    ``directions``: (p, 2 N_BUMPS) orthonormal rows, in the coefficient order of
    :func:`modulation_basis` (AM and PM of each bump in turn); ``variance_fraction``: the
    share of the training vectors' variance each holds; ``n_fitted``: how many unit-norm
    coefficient vectors they were fitted on (training units' pitted recordings);
    ``mean_direction``: their mean, scaled to unit length (the one-sided matched filter's
    template, module docstring), and ``mean_resultant_length`` the mean's length before that
    (1: every vector the same, about 0 for no preferred sign). Both None in a subspace saved
    before they existed (its ``rel_mf_*`` columns are then NaN).
    """

    directions: tuple[tuple[float, ...], ...]
    variance_fraction: tuple[float, ...]
    n_fitted: int
    n_bumps: int = N_BUMPS
    bump_width_mesh_periods: float = BUMP_WIDTH_MESH_PERIODS
    mean_direction: tuple[float, ...] | None = None
    mean_resultant_length: float | None = None

    def __post_init__(self):
        d = np.asarray(self.directions, float)
        require(d.ndim == 2 and d.shape[0] >= 1 and d.shape[1] == 2 * self.n_bumps, "ModulationSubspace",
                "directions", d.shape, f"must be (p >= 1, 2 n_bumps = {2 * self.n_bumps}) rows")
        require(self.n_bumps == N_BUMPS and self.bump_width_mesh_periods == BUMP_WIDTH_MESH_PERIODS,
                "ModulationSubspace", "n_bumps", (self.n_bumps, self.bump_width_mesh_periods),
                f"this gearml builds {N_BUMPS} bumps of width {BUMP_WIDTH_MESH_PERIODS} mesh periods")
        require(np.allclose(d @ d.T, np.eye(d.shape[0]), atol=1e-6), "ModulationSubspace", "directions",
                "not orthonormal", "must be orthonormal rows")
        require(len(self.variance_fraction) == d.shape[0], "ModulationSubspace", "variance_fraction",
                len(self.variance_fraction), f"must hold one value per direction ({d.shape[0]})")
        require(int(self.n_fitted) >= d.shape[0], "ModulationSubspace", "n_fitted", self.n_fitted,
                "must be at least the number of directions")
        require((self.mean_direction is None) == (self.mean_resultant_length is None), "ModulationSubspace",
                "mean_direction", "given without mean_resultant_length or the reverse", "must be given together")
        if self.mean_direction is not None:
            mu = np.asarray(self.mean_direction, float)
            require(mu.shape == (2 * self.n_bumps,) and abs(float(np.linalg.norm(mu)) - 1.0) < 1e-6,
                    "ModulationSubspace", "mean_direction", mu.shape, f"must be a unit vector of {2 * self.n_bumps}")
            require(0.0 < float(self.mean_resultant_length) <= 1.0 + 1e-9, "ModulationSubspace",
                    "mean_resultant_length", self.mean_resultant_length, "must be in (0, 1]")

    @property
    def dims(self) -> int:
        return len(self.directions)

    @property
    def matrix(self) -> np.ndarray:
        """(2 N_BUMPS, p): the directions as columns."""
        return np.asarray(self.directions, float).T

    @classmethod
    def fit(cls, coefficients, dims: int = 2) -> ModulationSubspace:
        """The ``dims`` leading directions of ``coefficients`` (rows: one recording's
        :func:`modulation_coefficients` at its labelled tooth), each row scaled to unit
        length first so that large pits do not outweigh the small ones the detector is for."""
        c = np.asarray(coefficients, float)
        dims = positive_int("ModulationSubspace.fit", "dims", dims, 1)
        require(c.ndim == 2 and c.shape[1] == 2 * N_BUMPS, "ModulationSubspace.fit", "coefficients", c.shape,
                f"must be (n, {2 * N_BUMPS})")
        norms = np.linalg.norm(c, axis=1)
        c = c[norms > 0] / norms[norms > 0, None]
        require(c.shape[0] >= dims, "ModulationSubspace.fit", "coefficients", c.shape[0],
                f"must hold at least dims = {dims} non-zero rows")
        _, sv, vt = np.linalg.svd(c, full_matrices=False)
        frac = sv ** 2 / np.sum(sv ** 2)
        mean = c.mean(axis=0)
        length = float(np.linalg.norm(mean))
        require(length > 1e-9, "ModulationSubspace.fit", "coefficients", "mean of the unit vectors is 0",
                "must have a mean direction")
        return cls(tuple(tuple(float(v) for v in row) for row in vt[:dims]),
                   tuple(float(f) for f in frac[:dims]), int(c.shape[0]),
                   mean_direction=tuple(float(v) for v in mean / length), mean_resultant_length=min(length, 1.0))

    def to_dict(self) -> dict:
        d = {"directions": [list(r) for r in self.directions], "variance_fraction": list(self.variance_fraction),
             "n_fitted": self.n_fitted, "n_bumps": self.n_bumps,
             "bump_width_mesh_periods": self.bump_width_mesh_periods}
        if self.mean_direction is not None:     # absent keys keep older subspaces' cache keys
            d.update(mean_direction=list(self.mean_direction), mean_resultant_length=self.mean_resultant_length)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ModulationSubspace:
        mu = d.get("mean_direction")
        return cls(tuple(tuple(float(v) for v in r) for r in d["directions"]),
                   tuple(float(v) for v in d["variance_fraction"]), int(d["n_fitted"]),
                   int(d.get("n_bumps", N_BUMPS)), float(d.get("bump_width_mesh_periods", BUMP_WIDTH_MESH_PERIODS)),
                   None if mu is None else tuple(float(v) for v in mu),
                   None if mu is None else float(d["mean_resultant_length"]))


def modulation_functions(subspace: ModulationSubspace, u_mesh_periods) -> np.ndarray:
    """(p, 2, len(u)): each learned direction as its amplitude modulation ``a(u)`` (row 0,
    relative to the mesh waveform) and phase modulation ``φ(u)`` (row 1, mesh periods), at
    ``u`` mesh periods after the tooth's engagement: what the subspace has learned a pit
    does to the mesh (for its figure)."""
    return _functions(np.asarray(subspace.directions, float), u_mesh_periods)


def mean_modulation_functions(subspace: ModulationSubspace, u_mesh_periods) -> np.ndarray:
    """(2, len(u)): the subspace's :attr:`~ModulationSubspace.mean_direction` (the one-sided
    matched filter's template) as ``a(u)`` and ``φ(u)``, as :func:`modulation_functions`."""
    require(subspace.mean_direction is not None, "ModulationSubspace", "mean_direction", None,
            "has no mean direction (a subspace saved before it existed)")
    return _functions(np.asarray(subspace.mean_direction, float)[None, :], u_mesh_periods)[0]


def _functions(directions: np.ndarray, u_mesh_periods) -> np.ndarray:
    """(p, 2, len(u)): coefficient rows ``directions`` (p, 2 N_BUMPS) as AM and PM functions."""
    u = np.asarray(u_mesh_periods, float)
    bumps = np.exp(-0.5 * ((u[None, :] - np.asarray(BUMP_CENTRES_MESH_PERIODS)[:, None])
                           / BUMP_WIDTH_MESH_PERIODS) ** 2)                           # (L, len(u))
    d = directions.reshape(directions.shape[0], N_BUMPS, 2)                             # (p, L, AM/PM)
    return np.einsum("plk,lu->pku", d, bumps)


def _kept(basis: np.ndarray, keep) -> np.ndarray:
    """``basis`` (teeth x 2(k-1) x columns) with the orders outside ``keep`` ((k-1,) bool, or
    None: all) set to 0 in both its real and its imaginary half."""
    if keep is None:
        return basis
    keep = np.asarray(keep, bool)
    require(2 * keep.size == basis.shape[1], "", "keep", keep.shape, f"must have one entry per order ({basis.shape[1] // 2})")
    return basis * np.concatenate([keep, keep])[None, :, None]


def _tooth_z(basis: np.ndarray, w: np.ndarray, subspace: ModulationSubspace) -> np.ndarray:
    """:func:`modulation_tooth_z` on a built (and cut) ``basis`` and the stacked ``w``."""
    basis = basis @ subspace.matrix                                                  # (Z, 2(k-1), p)
    p = subspace.dims
    z = np.full(basis.shape[0], np.nan)
    for t in range(basis.shape[0]):
        q, r = np.linalg.qr(basis[t])
        if np.min(np.abs(np.diag(r))) <= 1e-12 * max(1.0, np.max(np.abs(np.diag(r)))):
            continue                       # a baseline without mesh content: no template
        e = float(np.sum((q.T @ w) ** 2))
        z[t] = (2.0 * e - p) / math.sqrt(2.0 * p)
    return z


def _tooth_mf(basis: np.ndarray, w: np.ndarray, subspace: ModulationSubspace) -> np.ndarray:
    """:func:`modulation_tooth_mf` on a built (and cut) ``basis`` and the stacked ``w``."""
    require(subspace.mean_direction is not None, "ModulationSubspace", "mean_direction", None,
            "is needed by the matched filter (refit the subspace)")
    s = (basis @ np.asarray(subspace.mean_direction, float)[:, None])[..., 0]          # (Z, 2(k-1))
    norm = np.linalg.norm(s, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        # whitened coordinates have variance 1/2 each: sqrt(2) makes the statistic unit-variance
        t = math.sqrt(2.0) * (s @ w) / norm
    return np.where(norm > 1e-12 * max(1.0, float(np.max(norm, initial=0.0))), t, np.nan)


def _basis_and_white(white, baseline_spectrum, noise, teeth: int, keep) -> tuple[np.ndarray, np.ndarray]:
    """The teeth's templates cut to ``keep`` and ``white`` stacked, checked against each other:
    built once for both statistics."""
    basis = _kept(modulation_basis(baseline_spectrum, noise, teeth), keep)
    w = _stack(white)
    require(w.size == basis.shape[1], "", "white", np.asarray(white).shape,
            f"must have noise.size = {basis.shape[1] // 2} orders")
    return basis, w


def modulation_tooth_z(white, baseline_spectrum, noise, teeth: int, subspace: ModulationSubspace,
                       keep=None) -> np.ndarray:
    """(Z,) matched-subspace z-scores ``(2 E_k - p) / sqrt(2 p)`` of every pinion tooth
    (module docstring): about N(0, 1)-like (a standardised χ²_p) for a healthy recording.
    ``keep``: (k-1,) bool, the orders ``white`` holds (None: all); the templates are cut to
    them (the cold residual has no mesh orders)."""
    return _tooth_z(*_basis_and_white(white, baseline_spectrum, noise, teeth, keep), subspace)


def modulation_tooth_mf(white, baseline_spectrum, noise, teeth: int, subspace: ModulationSubspace,
                        keep=None) -> np.ndarray:
    """(Z,) one-sided matched-filter statistics ``sqrt(2) <w, s_k> / ||s_k||`` of every pinion
    tooth on the subspace's :attr:`~ModulationSubspace.mean_direction` (module docstring):
    N(0, 1) for a healthy recording, large and positive where the tooth's modulation has a
    pit's sign. NaN for a tooth without a template (a baseline without mesh content).
    ``keep`` as in :func:`modulation_tooth_z`."""
    require(subspace.mean_direction is not None, "ModulationSubspace", "mean_direction", None,
            "is needed by the matched filter (refit the subspace)")
    return _tooth_mf(*_basis_and_white(white, baseline_spectrum, noise, teeth, keep), subspace)


def _largest(values: np.ndarray, key: str, tooth_key: str) -> dict:
    if not np.any(np.isfinite(values)):
        return {key: float("nan"), tooth_key: -1.0}
    best = int(np.nanargmax(values))
    return {key: float(values[best]), tooth_key: float(best)}


def _nan_columns(prefix: str) -> dict:
    return {f"{prefix}mod_z_max": float("nan"), f"{prefix}mod_tooth": -1.0,
            f"{prefix}mf_z_max": float("nan"), f"{prefix}mf_tooth": -1.0}


def modulation_statistics(white, baseline_spectrum, noise, teeth: int, subspace: ModulationSubspace,
                          keep=None, prefix: str = "rel_") -> dict:
    """``<prefix>mod_z_max`` / ``_tooth`` and ``<prefix>mf_z_max`` / ``_tooth``: the largest
    tooth z-score of :func:`modulation_tooth_z` and of :func:`modulation_tooth_mf`, each with
    its tooth (NaN and -1 where no tooth has a template, and for the matched filter where the
    subspace has no mean direction). ``keep`` as in :func:`modulation_tooth_z`."""
    basis, w = _basis_and_white(white, baseline_spectrum, noise, teeth, keep)   # once for both
    out = _largest(_tooth_z(basis, w, subspace), f"{prefix}mod_z_max", f"{prefix}mod_tooth")
    if subspace.mean_direction is None:
        out.update({f"{prefix}mf_z_max": float("nan"), f"{prefix}mf_tooth": -1.0})
    else:
        out.update(_largest(_tooth_mf(basis, w, subspace), f"{prefix}mf_z_max", f"{prefix}mf_tooth"))
    return out


def _cold_inputs(pinion_tsa, teeth: int):
    """``(white, spectrum, noise, keep)`` of the recording's own TSA residual (orders 1 .. k-1,
    the Nyquist order left out), or None where its noise cannot be estimated."""
    spec = None if pinion_tsa is None else residual_spectrum(pinion_tsa, teeth)
    if spec is None:
        return None
    k = spec.spectrum.size - 1
    keep = spec.nonmesh[1:k]
    noise = spec.noise[1:k]
    return white_orders(spec.spectrum[1:k], noise, keep), spec.spectrum, noise, keep


def cold_modulation_statistics(pinion_tsa, teeth: int, subspace: ModulationSubspace) -> dict:
    """:data:`COLD_MODULATION_KEYS`: the same two statistics with no baseline, on the
    recording's own TSA residual (module docstring, *Cold*); NaN and -1 where there is no TSA
    (``pinion_tsa`` None) or its noise cannot be estimated."""
    cold = _cold_inputs(pinion_tsa, teeth)
    if cold is None:
        return _nan_columns("tsa_")
    white, spectrum, noise, keep = cold
    return modulation_statistics(white, spectrum, noise, teeth, subspace, keep, prefix="tsa_")


def cold_modulation_coefficients(pinion_tsa, teeth: int, tooth: int) -> np.ndarray | None:
    """The modulation coefficients (``2 N_BUMPS``) of the recording's own TSA residual at
    ``tooth``: what a subspace for a cold model (``features.modulation`` without
    ``features.baseline``) is fitted on; None where the noise cannot be estimated."""
    cold = _cold_inputs(pinion_tsa, teeth)
    if cold is None:
        return None
    white, spectrum, noise, keep = cold
    basis = _kept(modulation_basis(spectrum, noise, teeth, [int(tooth)]), keep)[0]
    return modulation_coefficients(white, basis)


def modulation_columns(pinion_tsa, pinion_baseline, teeth: int, subspace: ModulationSubspace) -> dict:
    """:data:`MODULATION_KEYS` of one recording: its pinion TSA
    (:class:`~gearml.features.tsa.TSAResult`) against its unit's pinion
    :class:`~gearml.features.baseline.TSABaseline` at its operating point, through
    :func:`~gearml.features.baseline.whitened_difference` and :func:`modulation_statistics`;
    and the cold statistics of :func:`cold_modulation_statistics` on the TSA alone; NaN and -1
    where the TSA (every column) or the baseline (the ``rel_`` ones) is None. The one code path
    of the training features and of ``gearml.predict``, so their inputs are the same."""
    out = cold_modulation_statistics(pinion_tsa, teeth, subspace)
    if pinion_tsa is None or pinion_baseline is None:
        return {**_nan_columns("rel_"), **out}
    wd = whitened_difference(pinion_tsa, pinion_baseline, teeth)
    return {**modulation_statistics(wd.white, pinion_baseline.spectrum, wd.noise, teeth, subspace), **out}
