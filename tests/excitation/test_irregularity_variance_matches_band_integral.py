"""Issue 5 acceptance: the sample variance of each synthesized component, averaged over 200 seeds, is within
3 % of the band integral of its one-sided PSD (the convention: variance = integral of S dOmega over the band).

Tolerance: the expected sample variance equals the band integral exactly (line powers are the exact bin
integrals, phases uniform); a 1000 m window of the 1600 m FFT period leaves a seed-to-seed scatter of about
0.7 % / sqrt(200)-averaged (measured), so 3 % is > 4 standard errors.
"""

import numpy as np
import pytest

from tbcstudy.core.excitation import irregularity as irr
from tbcstudy.core.model.build import read_irregularity_psd

BAND = irr.wavenumber_band((1.0, 80.0))


@pytest.mark.parametrize("name", ["german_low", "german_high"])
def test_irregularity_variance_matches_band_integral(name):
    psd = read_irregularity_psd(name)
    target = np.array([psd.band_variance(c, BAND) for c in irr.COMPONENTS])
    var = np.array([irr.synthesize_components(psd, BAND, 1000.0, 0.1, seed).var(axis=-1) for seed in range(200)])
    ratio = var.mean(axis=0) / target
    print(name, dict(zip(irr.COMPONENTS, np.round(ratio - 1.0, 5), strict=True)))
    np.testing.assert_allclose(ratio, 1.0, atol=0.03)


def test_irregularity_rms_matches_verification_reference_values():
    # verification.md V9: one-sided sigma^2 = integral S dOmega, low interference 1-80 m
    psd = read_irregularity_psd("german_low")
    rms = {c: np.sqrt(psd.band_variance(c, BAND)) for c in irr.COMPONENTS}
    np.testing.assert_allclose([rms["vertical_profile"], rms["alignment"], rms["cross_level"], rms["gauge"]],
                               [2.07e-3, 1.50e-3, 1.17e-3, 0.32e-3], rtol=0.01)
    high = read_irregularity_psd("german_high")
    np.testing.assert_allclose([np.sqrt(high.band_variance("vertical_profile", BAND)),
                                np.sqrt(high.band_variance("alignment", BAND))], [3.39e-3, 2.56e-3], rtol=0.01)
    assert np.sqrt(psd.band_variance("vertical_profile", irr.wavenumber_band((2.0, 120.0)))) == \
        pytest.approx(2.57e-3, rel=0.01)


def test_full_period_sample_variance_equals_line_power_sum_exactly():
    # Parseval on the FFT grid: a sample spanning the whole period has exactly the summed line powers
    psd = read_irregularity_psd("german_low")
    n_period = 2 ** 15
    dx = 0.1
    powers = irr.spectral.line_powers(psd.vertical_profile, BAND, 2 * np.pi / (n_period * dx), n_period // 2)
    assert powers.sum() == pytest.approx(psd.band_variance("vertical_profile", BAND), rel=1e-10)
    r = irr.spectral.synthesize(powers, np.random.default_rng(0).uniform(0, 2 * np.pi, n_period // 2),
                                n_period, n_period, dx)
    assert np.mean(r ** 2) == pytest.approx(powers.sum(), rel=1e-12)
