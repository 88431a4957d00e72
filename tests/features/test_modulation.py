"""The learned matched-subspace detector of a tooth's mesh modulation (gearml.features.modulation)."""

from __future__ import annotations

import numpy as np
import pytest

from gearml.features.modulation import (BUMP_CENTRES_MESH_PERIODS, BUMP_WIDTH_MESH_PERIODS, N_BUMPS,
                                        ModulationSubspace, modulation_basis, modulation_coefficients,
                                        modulation_statistics, modulation_tooth_mf, modulation_tooth_z)

Z = 19
K = 400                       # orders 1 .. K-1 kept; angle grid n = 2K


def _mesh_spectrum(rng):
    """A baseline spectrum with content only at the first mesh harmonics (orders m Z)."""
    spec = np.zeros(K + 10, complex)
    for m in range(1, (K - 1) // Z + 1):
        spec[m * Z] = (1.0 / m) * np.exp(1j * rng.uniform(0, 2 * np.pi))
    return spec


def _am_signature(spec, tooth: int, amplitude: float, centre: float = 0.9, width: float = 0.3):
    """``a(u) h(u)`` with a Gaussian modulation centred ``centre`` mesh periods after
    ``tooth``'s engagement: the rfft orders 1 .. K-1 (the module's layout), by direct
    construction in the angle domain."""
    n = 2 * K
    H = np.zeros(K + 1, complex)
    H[:K] = spec[:K]
    h = np.fft.irfft(H, n=n) * n
    u = np.arange(n) * Z / n
    rel = (u - tooth + Z / 2) % Z - Z / 2
    a = amplitude * np.exp(-0.5 * ((rel - centre) / width) ** 2)
    return (np.fft.rfft(a * h) / n)[1:K]


def _am_fitted(rng, centres: tuple[float, float]):
    """``(spec, noise, B, subspace)``: a mesh spectrum in unit noise, its templates, and a
    subspace fitted on noise-free AM signatures at teeth 0, 3, 5, 8 centred uniformly in
    ``centres`` mesh periods after each engagement."""
    spec = _mesh_spectrum(rng)
    noise = np.ones(K - 1)
    B = modulation_basis(spec, noise, Z)
    fit = [modulation_coefficients(_am_signature(spec, t, 1.0, rng.uniform(*centres)), B[t]) for t in (0, 3, 5, 8)]
    return spec, noise, B, ModulationSubspace.fit(fit, dims=2)


def _white_noise(rng, size):
    """Complex noise of unit power per order (real and imaginary parts of variance 1/2)."""
    return (rng.standard_normal(size) + 1j * rng.standard_normal(size)) / np.sqrt(2.0)


def test_basis_columns_are_the_modulated_mesh_waveform_at_the_tooth():
    """Column 2l of tooth t is h(u) b_l(u - t) whitened: check it against a direct
    construction, and that tooth t's templates are tooth 0's turned by t pitches when h is
    mesh-periodic (order j times exp(-2πi j t / Z)), up to the sampling of the bumps on a
    grid that is not a whole number of samples a tooth (orders below K/2, 1e-3 of the norm)."""
    rng = np.random.default_rng(0)
    spec = _mesh_spectrum(rng)
    noise = rng.uniform(0.5, 2.0, K - 1)
    B = modulation_basis(spec, noise, Z)
    assert B.shape == (Z, 2 * (K - 1), 2 * N_BUMPS)
    direct = _am_signature(spec, 4, 1.0, BUMP_CENTRES_MESH_PERIODS[3], BUMP_WIDTH_MESH_PERIODS) / np.sqrt(noise)
    np.testing.assert_allclose(B[4, :, 6], np.concatenate([direct.real, direct.imag]), atol=1e-12)
    j = np.arange(1, K)
    c0 = B[0, :K - 1, :] + 1j * B[0, K - 1:, :]
    c7 = B[7, :K - 1, :] + 1j * B[7, K - 1:, :]
    low = j < K // 2
    err = np.linalg.norm((c7 - c0 * np.exp(-2j * np.pi * j * 7 / Z)[:, None])[low], axis=0)
    assert np.all(err < 1e-3 * np.linalg.norm(c0[low], axis=0))


def test_healthy_z_scores_are_a_standardised_chi_square():
    """Unit-power complex noise: every tooth's 2E is χ²_p, so z = (2E - p)/sqrt(2p) has mean
    0 and variance 1 (over 400 noise draws)."""
    rng = np.random.default_rng(1)
    spec = _mesh_spectrum(rng)
    noise = np.ones(K - 1)
    sub = ModulationSubspace.fit(rng.standard_normal((50, 2 * N_BUMPS)), dims=2)
    z = np.array([modulation_tooth_z(_white_noise(rng, K - 1), spec, noise, Z, sub) for _ in range(400)])
    assert abs(z.mean()) < 0.06 and abs(z.var() - 1.0) < 0.12


def test_an_amplitude_modulation_on_one_tooth_is_found_on_that_tooth():
    """A pit-like AM of the mesh waveform at tooth 11, in unit noise: the subspace fitted
    on noise-free coefficient vectors of the same shape at other teeth names tooth 11 with
    a z-score far above the healthy range, and the full detector on the noise alone does not."""
    rng = np.random.default_rng(2)
    spec, noise, B, sub = _am_fitted(rng, (0.7, 1.1))
    s = _am_signature(spec, 11, 1.0)
    scale = 6.0 / np.linalg.norm(s)          # a matched-filter deflection of 6·sqrt(2)
    st = modulation_statistics(scale * s + _white_noise(rng, K - 1), spec, noise, Z, sub)
    assert st["rel_mod_tooth"] == 11 and st["rel_mod_z_max"] > 15
    healthy = modulation_statistics(_white_noise(rng, K - 1), spec, noise, Z, sub)
    assert healthy["rel_mod_z_max"] < 6


def test_fit_recovers_the_direction_of_noisy_coefficient_vectors():
    """Unit-norm rows scattered about one direction (either sign): the first direction is it."""
    rng = np.random.default_rng(3)
    d = rng.standard_normal(2 * N_BUMPS)
    d /= np.linalg.norm(d)
    rows = np.sign(rng.standard_normal((200, 1))) * (d + 0.1 * rng.standard_normal((200, 2 * N_BUMPS)))
    sub = ModulationSubspace.fit(rows * rng.uniform(0.1, 10.0, (200, 1)), dims=2)
    assert abs(np.dot(sub.matrix[:, 0], d)) > 0.99 and sub.variance_fraction[0] > 0.8
    assert sub.n_fitted == 200 and ModulationSubspace.from_dict(sub.to_dict()) == sub


def test_bad_subspaces_and_inputs_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="directions"):
        ModulationSubspace(((1.0, 0.0),), (1.0,), 5)
    with pytest.raises(ValueError, match="orthonormal"):
        ModulationSubspace((tuple([1.0] * 2 * N_BUMPS),), (1.0,), 5)
    with pytest.raises(ValueError, match="dims"):
        ModulationSubspace.fit(np.ones((1, 2 * N_BUMPS)), dims=2)
    with pytest.raises(ValueError, match="noise"):
        modulation_basis(np.ones(50, complex), np.zeros(30), Z)


def test_modulation_functions_are_the_bumps_weighted_by_the_directions():
    """A direction that is bump 3's AM coefficient alone is that Gaussian in a(u) and zero in
    φ(u); one that is bump 5's PM coefficient the reverse."""
    from gearml.features.modulation import modulation_functions
    d = np.zeros((2, 2 * N_BUMPS))
    d[0, 2 * 3] = 1.0
    d[1, 2 * 5 + 1] = 1.0
    sub = ModulationSubspace(tuple(map(tuple, d)), (0.6, 0.3), 10)
    u = np.linspace(-0.5, 2.5, 121)
    f = modulation_functions(sub, u)
    gauss = lambda c: np.exp(-0.5 * ((u - c) / BUMP_WIDTH_MESH_PERIODS) ** 2)  # noqa: E731
    np.testing.assert_allclose(f[0, 0], gauss(BUMP_CENTRES_MESH_PERIODS[3]), atol=1e-12)
    np.testing.assert_allclose(f[1, 1], gauss(BUMP_CENTRES_MESH_PERIODS[5]), atol=1e-12)
    assert np.all(f[0, 1] == 0) and np.all(f[1, 0] == 0)
    # the mean direction drawn the same way; a subspace without one is refused by name
    from gearml.features.modulation import mean_modulation_functions
    with_mean = ModulationSubspace(sub.directions, sub.variance_fraction, 10, mean_direction=tuple(d[0]),
                                   mean_resultant_length=0.5)
    np.testing.assert_array_equal(mean_modulation_functions(with_mean, u), f[0])
    with pytest.raises(ValueError, match="mean_direction"):
        mean_modulation_functions(sub, u)


def test_healthy_matched_filter_statistics_are_standard_normal():
    """Unit-power complex noise: every tooth's one-sided matched filter sqrt(2)<w, s>/||s|| is
    N(0, 1) (over 400 noise draws: mean 0, variance 1, and symmetric about 0)."""
    rng = np.random.default_rng(4)
    spec = _mesh_spectrum(rng)
    noise = np.ones(K - 1)
    sub = ModulationSubspace.fit(rng.standard_normal((50, 2 * N_BUMPS)) + 1.0, dims=2)
    t = np.array([modulation_tooth_mf(_white_noise(rng, K - 1), spec, noise, Z, sub) for _ in range(400)])
    assert t.shape == (400, Z) and np.all(np.isfinite(t))
    assert abs(t.mean()) < 0.03 and abs(t.var() - 1.0) < 0.06 and abs(np.mean(t > 0) - 0.5) < 0.02


def test_the_matched_filter_finds_the_tooth_and_knows_the_sign():
    """A pit-like AM at tooth 11 whose coefficients lie along the fitted mean direction: its
    statistic there is the closed-form deflection sqrt(2) ||s|| (noise-free), the largest of
    the teeth; the same modulation with the opposite sign -- not what a pit does -- gives a
    negative statistic (the one-sided test does not fire), where the energy detector, blind
    to the sign, fires on both."""
    rng = np.random.default_rng(5)
    spec, noise, B, sub = _am_fitted(rng, (0.8, 1.0))
    assert sub.mean_resultant_length > 0.9
    s = B[11] @ np.asarray(sub.mean_direction)
    s = (s[:K - 1] + 1j * s[K - 1:]) * (4.0 / np.linalg.norm(s))       # ||s|| = 4
    t = modulation_tooth_mf(s, spec, noise, Z, sub)
    assert int(np.argmax(t)) == 11 and t[11] == pytest.approx(4.0 * np.sqrt(2.0), rel=1e-9)
    w = _white_noise(rng, K - 1)
    up, down = (modulation_statistics(sign * s + w, spec, noise, Z, sub) for sign in (1.0, -1.0))
    assert up["rel_mf_tooth"] == 11 and up["rel_mf_z_max"] > 3.5
    assert modulation_tooth_mf(-s + w, spec, noise, Z, sub)[11] < 0
    assert up["rel_mod_z_max"] > 5 and down["rel_mod_z_max"] > 5


def test_the_mean_direction_is_fitted_saved_and_optional():
    """All rows along one direction (any positive scale): the mean direction is it, with
    resultant length 1; saved and read back exactly; a subspace saved before the field existed
    reads back without it, gives NaN matched-filter columns and keeps its old dict (and so its
    feature-cache key); a mean direction that is not a unit vector is refused."""
    rng = np.random.default_rng(6)
    d = rng.standard_normal(2 * N_BUMPS)
    d /= np.linalg.norm(d)
    sub = ModulationSubspace.fit(d[None, :] * rng.uniform(0.5, 2.0, (30, 1)) + 1e-9 * rng.standard_normal((30, 16)))
    np.testing.assert_allclose(sub.mean_direction, d, atol=1e-6)
    assert sub.mean_resultant_length == pytest.approx(1.0, abs=1e-6)
    assert ModulationSubspace.from_dict(sub.to_dict()) == sub
    old = {k: v for k, v in sub.to_dict().items() if k not in ("mean_direction", "mean_resultant_length")}
    legacy = ModulationSubspace.from_dict(old)
    assert legacy.mean_direction is None and legacy.to_dict() == old
    spec = _mesh_spectrum(rng)
    st = modulation_statistics(_white_noise(rng, K - 1), spec, np.ones(K - 1), Z, legacy)
    assert np.isnan(st["rel_mf_z_max"]) and st["rel_mf_tooth"] == -1 and np.isfinite(st["rel_mod_z_max"])
    with pytest.raises(ValueError, match="mean_direction"):
        ModulationSubspace(sub.directions, sub.variance_fraction, 30, mean_direction=tuple(2 * d),
                           mean_resultant_length=1.0)
    with pytest.raises(ValueError, match="mean direction"):
        ModulationSubspace.fit(np.vstack([d, -d]))


def _tsa_result(rng, wave, revolutions: int, noise_rms: float):
    """A TSAResult of ``revolutions`` copies of ``wave`` (one revolution) in white noise."""
    from gearml.features.tsa import TSAResult
    n = wave.size
    revs = wave[None, :] + noise_rms * rng.standard_normal((revolutions, n))
    return TSAResult(revs.mean(axis=0), np.arange(n) * 2 * np.pi / n, revolutions, n,
                     np.arange(revolutions + 1, dtype=float), revs)


def test_cold_statistics_need_no_baseline_and_find_the_tooth():
    """No baseline: a perfect gear's mesh-periodic TSA in noise scores like noise (the cold
    z-scores over 100 draws have mean about 0), the same TSA with a pit-like AM on tooth 11
    names tooth 11 with both cold statistics far above that; modulation_columns gives the cold
    columns without a baseline and NaN rel_ columns."""
    from gearml.features.modulation import cold_modulation_statistics, modulation_columns
    rng = np.random.default_rng(7)
    spec, noise, B, sub = _am_fitted(rng, (0.8, 1.0))
    n = 2 * K
    H = np.zeros(K + 1, complex)
    H[:K] = spec[:K]
    h = np.fft.irfft(H, n=n) * n
    healthy = [cold_modulation_statistics(_tsa_result(rng, h, 40, 0.05), Z, sub) for _ in range(100)]
    z_h = np.array([c["tsa_mod_z_max"] for c in healthy])
    mf_h = np.array([c["tsa_mf_z_max"] for c in healthy])
    u = np.arange(n) * Z / n
    rel = (u - 11 + Z / 2) % Z - Z / 2
    pitted = h * (1.0 + 0.02 * np.exp(-0.5 * ((rel - 0.9) / 0.3) ** 2))
    st = modulation_columns(_tsa_result(rng, pitted, 40, 0.05), None, Z, sub)
    assert st["tsa_mod_tooth"] == 11 and st["tsa_mf_tooth"] == 11
    assert st["tsa_mod_z_max"] > np.max(z_h) + 10 and st["tsa_mf_z_max"] > np.max(mf_h) + 5
    assert np.isnan(st["rel_mod_z_max"]) and st["rel_mf_tooth"] == -1
    # the max of 19 standardised scores of noise: centred a little above 0, never huge
    assert 0.0 < np.median(mf_h) < 3.0 and np.max(z_h) < 10.0
