"""ISO 8608 road profiles: the displacement PSD of the road classes and seeded sampled tracks."""

from __future__ import annotations

import numpy as np

#: ISO 8608:2016 Table: geometric mean Gd(n0) per class [m^3]; class bounds are x0.5 and x2.
ISO8608_CLASSES = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}
#: ISO 8608 reference spatial frequency [cycles/m].
ISO8608_N0 = 0.1


def iso8608_psd(n, gd_n0: float, waviness: float = 2.0):
    """ISO 8608 displacement PSD Gd(n) = Gd(n0) (n / n0)^-w [m^3], n in cycles/m."""
    return gd_n0 * (np.asarray(n, dtype=float) / ISO8608_N0) ** (-waviness)


def _psd_integral(a, b, gd_n0: float, waviness: float):
    """Integral of Gd(n) dn from a to b [m^2] (a, b arrays or scalars, 0 < a <= b)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c = gd_n0 * ISO8608_N0**waviness
    if abs(waviness - 1.0) < 1e-12:
        return c * np.log(b / a)
    e = 1.0 - waviness
    return c * (b**e - a**e) / e


def iso8608_profile(
    gd_n0: float,
    waviness: float,
    band: tuple[float, float],
    length: float,
    resolution: float,
    seed: int,
    taper: float = 0.0,
    n_tracks: int = 2,
) -> np.ndarray:
    """Seeded ISO 8608 road profile(s), shape (n_tracks, N) [m], samples at x = i * resolution.

    Sum of harmonics at n_k = k / L with random phases, evaluated by inverse FFT.  Each
    harmonic carries the exact PSD power of its bin, A_k^2 / 2 = int Gd(n) dn over
    [n_k - dn/2, n_k + dn/2] clipped to ``band``, so the variance equals the band integral
    of Gd(n) and the periodogram of one realisation is the ISO PSD (no chi-square scatter).
    The last sample repeats the first (the sum is L-periodic).  A raised-cosine ``taper``
    [m] at each end brings z and dz/dx to zero.  Track j uses the j-th phase draw of
    ``numpy.random.default_rng(seed)``, so track 0 is the same for any n_tracks.
    """
    m = int(round(length / resolution))
    dn = 1.0 / (m * resolution)
    k = np.arange(m // 2 + 1)
    lo = np.clip((k - 0.5) * dn, band[0], band[1])
    hi = np.clip((k + 0.5) * dn, band[0], band[1])
    power = np.where(hi > lo, _psd_integral(np.maximum(lo, 1e-300), hi, gd_n0, waviness), 0.0)
    power[0] = 0.0  # no mean
    if m % 2 == 0:
        power[-1] = 0.0  # the Nyquist bin is real-only; leave it out rather than halve it
    amp = np.sqrt(2.0 * power)
    rng = np.random.default_rng(seed)
    x = np.arange(m + 1) * resolution
    if taper > 0.0:
        r = np.clip(np.minimum(x, x[-1] - x) / taper, 0.0, 1.0)
        window = 0.5 * (1.0 - np.cos(np.pi * r))
    else:
        window = np.ones_like(x)
    out = np.empty((n_tracks, m + 1))
    for j in range(n_tracks):
        phase = rng.uniform(0.0, 2.0 * np.pi, k.size)
        z = np.fft.irfft(0.5 * m * amp * np.exp(1j * phase), n=m)
        out[j, :m] = z
        out[j, m] = z[0]
        out[j] *= window
    return out
