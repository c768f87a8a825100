"""Magic Formula radii and vertical force: Re, Fz(rho), loaded radius, contact patch, carcass.

MFeval 4.3.1's ``calculateRe``, ``calculateFz62`` / ``calculateRhoRl``, ``calculateContactPatch``
and the relaxation-length section of ``calculateFx0``/``calculateFy0``: Besselink, Schmeitz &
Pacejka (2010) eqns 1-19 (``[Eqn (n) paper]``) and the MF 5.2 / 6.2 equation manuals.
"""

from __future__ import annotations

import math

from .mf_base import export_indices, mf_jit, mf_section, pressure_increment

export_indices(globals())  # PCX1 = ..., FNOMIN = ...


@mf_jit
def re_of_omega(p, fz, omega, dpi):
    """Free-spinning radius and effective rolling radius at spin rate omega."""
    r0 = p[UNLOADED_RADIUS]
    fz0 = p[FNOMIN]
    romega = r0 * (p[Q_RE0] + p[Q_V1] * ((omega * r0) / p[LONGVL]) ** 2)  # [Eqn (1) paper] centrifugal growth
    cz = p[VERTICAL_STIFFNESS] * (1.0 + p[PFZ1] * dpi)                    # [Eqn (5) paper]
    re = romega - (fz0 / cz) * (p[DREFF] * math.atan(p[BREFF] * (fz / fz0)) + p[FREFF] * (fz / fz0))  # [Eqn (7) paper]
    return re, romega


@mf_jit
def re_iterate(p, fz, kappa, vx, dpi):
    """MFeval calculateRe without omega: iterate Re <-> omega = (1+kappa) Vx / Re (2.5)."""
    r0 = p[UNLOADED_RADIUS]
    re = r0 * 0.965
    re_old = r0
    omega = 0.0
    romega = r0
    n = 0
    while abs(re_old - re) > 1e-9 and n < 100:
        re_old = re
        omega = (kappa * vx + vx) / re  # [Eqn (2.5) Page 65 - Book]
        re, romega = re_of_omega(p, fz, omega, dpi)
        n += 1
    return re, romega, omega


@mf_jit
def fz62(p, gamma, omega, romega, dpi, rl, fx, fy):
    """MF 6.2 vertical force from loaded radius (MF-Tyre/MF-Swift 6.2 manual); MFeval calculateFz62.

    Returns (Fz, rho_z)."""
    r0 = p[UNLOADED_RADIUS]
    fz0 = p[FNOMIN]
    q_fz1 = math.sqrt((p[VERTICAL_STIFFNESS] * r0 / fz0) ** 2 - 4.0 * p[Q_FZ2])          # [Eqn (4) paper]
    sfyg = (p[Q_FYS1] + p[Q_FYS2] * (rl / romega) + p[Q_FYS3] * (rl / romega) ** 2) * gamma
    rho_zfr = romega - rl
    if not rho_zfr > 0.0:
        rho_zfr = 0.0
    rtw = (1.075 - 0.5 * p[ASPECT_RATIO]) * p[WIDTH]                                     # reference tread width
    rho_zg = (((p[Q_CAM1] * rl + p[Q_CAM2] * rl * rl) * gamma) ** 2 * (rtw / 8.0) * abs(math.tan(gamma))
              / ((p[Q_CAM1] * romega + p[Q_CAM2] * romega * romega) * gamma) ** 2
              - (p[Q_CAM3] * rho_zfr * abs(gamma)))                                       # camber deflection
    if math.isnan(rho_zg):
        rho_zg = 0.0
    rho_z = rho_zfr + rho_zg
    if not rho_z > 1e-12:
        rho_z = 1e-12
    fcorr = ((1.0 + p[Q_V2] * (r0 / p[LONGVL]) * abs(omega) - ((p[Q_FCX] * fx) / fz0) ** 2
              - ((rho_z / r0) ** p[Q_FCY2] * (p[Q_FCY] * (fy - sfyg) / fz0)) ** 2) * (1.0 + p[PFZ1] * dpi))
    fz = fcorr * (q_fz1 * (rho_z / r0) + p[Q_FZ2] * (rho_z / r0) ** 2) * fz0
    return fz, rho_z


@mf_jit
def rl62(p, gamma, omega, romega, dpi, fx, fy, fz):
    """Loaded radius for MF 6.2 by MFeval's secant iteration (start 0.95 R0, R0; |dFz| <= FNOMIN 1e-6; <= 20 calls)."""
    r0 = p[UNLOADED_RADIUS]
    tol = p[FNOMIN] * 1e-6
    x0 = 0.95 * r0
    x1 = r0
    y0 = fz62(p, gamma, omega, romega, dpi, x0, fx, fy)[0] - fz
    y1 = fz62(p, gamma, omega, romega, dpi, x1, fx, fy)[0] - fz
    x = x1
    for _ in range(3, 21):
        x = x1 - (x1 - x0) / (y1 - y0) * y1
        y = fz62(p, gamma, omega, romega, dpi, x, fx, fy)[0] - fz
        if not abs(y) > tol:
            return x
        if abs(y1) < abs(y0):
            x0 = x1
            y0 = y1
        x1 = x
        y1 = y
    return x


@mf_section
def loaded_radius(p, gamma, omega, romega, dpi, fx, fy, ufz, fz, fz_low, is62):
    """Loaded radius, deflection and vertical stiffness (Rl, rho, Cz): MF 6.2 by the secant
    iteration of Fz62 at the given load ``ufz``, else from the load ``fz_low`` limited to
    [FZMIN, FZMAX] (A3.2, A3.3); ``fz`` is the load limited to FZMAX only."""
    r0 = p[UNLOADED_RADIUS]
    fnom = p[FNOMIN]
    if is62:
        rl = rl62(p, gamma, omega, romega, dpi, fx, fy, ufz)
        rho = fz62(p, gamma, omega, romega, dpi, rl, fx, fy)[1]
        if fz == 0.0:
            rho = 1e-6
        return rl, rho, fz / rho
    q_fz2 = p[Q_FZ2]
    q_fz1 = math.sqrt((p[VERTICAL_STIFFNESS] * r0 / fnom) ** 2 - 4.0 * q_fz2)          # [Eqn (4) paper]
    ext = ((1.0 + p[Q_V2] * (r0 / p[LONGVL]) * abs(omega) - (p[Q_FCX] * fx / fnom) ** 2 - (p[Q_FCY] * fy / fnom) ** 2)
           * (1.0 + p[PFZ1] * dpi) * fnom)                                              # (A3.3) Book p. 619
    c = -(fz_low / ext)
    if q_fz2 != 0.0:
        xr = (-q_fz1 + math.sqrt(q_fz1 * q_fz1 - 4.0 * q_fz2 * c)) / (2.0 * q_fz2)
    else:
        xr = -c / q_fz1
    rho = xr * r0
    if not rho > 0.0:
        rho = 0.0
    rl = romega - rho                                                                   # (A3.2)
    if not rl > 0.0:
        rl = 0.0
    if fz_low == 0.0:
        rho = 1e-6
    return rl, rho, fz_low / rho


@mf_section
def contact_patch(p, fz, dpi, is52):
    """Contact patch half length a and half width b [m] (paper eqns 9, 10 / MF 5.2 manual)."""
    r0 = p[UNLOADED_RADIUS]
    fnom = p[FNOMIN]
    ncz = p[VERTICAL_STIFFNESS] * (1.0 + p[PFZ1] * dpi)
    fzc = fz
    if (r0 - fzc / ncz) - (p[RIM_RADIUS] + p[BOTTOM_OFFST]) < 0.0:
        fzc = (r0 - p[RIM_RADIUS] - p[BOTTOM_OFFST]) * ncz          # bottoming (MFeval)
    if is52:
        q_a1 = p[Q_A1]
        q_a2 = p[Q_A2]
        if q_a1 == 0.0 and q_a2 == 0.0:
            y = math.log10(r0 * (p[VERTICAL_STIFFNESS] / fnom))
            q_a1 = -0.0388 * y ** 3 + 0.2509 * y ** 2 + -0.6283 * y + 0.6279
            q_a2 = 1.693 * q_a1 ** 2
        a = r0 * (q_a2 * (fzc / fnom) + q_a1 * math.sqrt(fzc / fnom))
        b = p[WIDTH] / 2.0
    else:
        zr = fzc / (ncz * r0)
        a = r0 * (p[Q_RA2] * zr + p[Q_RA1] * math.sqrt(zr))                             # (9)
        b = p[WIDTH] * (p[Q_RB2] * zr + p[Q_RB1] * zr ** (1.0 / 3.0))                   # (10)
    return a, b


@mf_section
def carcass(p, fz, dfz, dpi, gamma, kxk, kya, fz0p, is52):
    """Carcass stiffness Cx, Cy [N/m] and relaxation lengths sigma_x, sigma_y [m] (paper 17-19)."""
    r0 = p[UNLOADED_RADIUS]
    cxs = p[LONGITUDINAL_STIFFNESS] * (1.0 + p[PCFX1] * dfz + p[PCFX2] * dfz * dfz) * (1.0 + p[PCFX3] * dpi)  # (17)
    cys = p[LATERAL_STIFFNESS] * (1.0 + p[PCFY1] * dfz + p[PCFY2] * dfz * dfz) * (1.0 + p[PCFY3] * dpi)      # (18)
    if is52:
        sigmax = (p[PTX1] + p[PTX2] * dfz) * math.exp(-p[PTX3] * dfz) * p[LSGKP] * r0 * fz / p[FNOMIN]
        sigmay = (p[PTY1] * math.sin(2.0 * math.atan(fz / (p[PTY2] * fz0p))) * (1.0 - p[PKY3] * abs(gamma))
                  * r0 * p[LFZO] * p[LSGAL])
    else:
        sigmax = abs(kxk / cxs)                                                         # (19)
        sigmay = abs(kya / cys)
    return cxs, cys, sigmax, sigmay


@mf_jit
def effective_rolling_radius(p, fz, omega, pressure):
    """Effective rolling radius Re [m] at load fz [N], spin rate omega [rad/s].

    MF 6.1 formula (Besselink et al. 2010, eqns 1, 5, 7); MFeval uses the same
    for MF 5.2 files (with readTIR defaults Q_RE0 = 1, Q_V1 = 0, PFZ1 = 0)::

        Romega = R0 (Q_RE0 + Q_V1 (omega R0 / V0)^2)
        Re = Romega - Fz0/Cz (DREFF atan(BREFF Fz/Fz0) + FREFF Fz/Fz0),
        Cz = VERTICAL_STIFFNESS (1 + PFZ1 dpi)

    pressure <= 0 means INFLPRES.  fz < 0 is taken as 0.
    """
    pr = pressure if pressure > 0.0 else p[INFLPRES]
    dpi = pressure_increment(p, pr)
    if fz < 0.0:
        fz = 0.0
    return re_of_omega(p, fz, omega, dpi)[0]


@mf_jit
def vertical_force(p, deflection, deflection_rate, omega, fx, fy, gamma, pressure):
    """Tyre vertical force Fz [N] from radial deflection, clamped to >= 0.

    deflection [m]: ``Romega - Rl`` with Rl the loaded radius and Romega the
    free-spinning radius (``R0 (Q_RE0 + Q_V1 (omega R0/V0)^2)``, = R0 for
    usual files).  deflection_rate [m/s] > 0 when compressing.

    * MF 6.1:  Fz = (1 + Q_V2 R0/V0 |omega| - (Q_FCX Fx/Fz0)^2 - (Q_FCY Fy/Fz0)^2)
      (1 + PFZ1 dpi) (Q_FZ1 rho/R0 + Q_FZ2 (rho/R0)^2) Fz0, with
      Q_FZ1 = sqrt((Cz R0/Fz0)^2 - 4 Q_FZ2) (Book A3.3; paper eqn 4).
    * MF 6.2:  the 6.2 equation-manual form with camber deflection and
      Q_FCY2 / Q_FYS terms (MFeval calculateFz62).
    * MF 5.2:  linear, VERTICAL_STIFFNESS * deflection.

    Plus VERTICAL_DAMPING * deflection_rate.  A lifted wheel (deflection <= 0)
    carries no force; the total is never negative (the road cannot pull).
    """
    if not deflection > 0.0:
        return 0.0
    pr = pressure if pressure > 0.0 else p[INFLPRES]
    dpi = pressure_increment(p, pr)
    r0 = p[UNLOADED_RADIUS]
    fnom = p[FNOMIN]
    f = p[FITTYP]
    if f == 62.0:
        romega = r0 * (p[Q_RE0] + p[Q_V1] * ((omega * r0) / p[LONGVL]) ** 2)
        fz = fz62(p, gamma, omega, romega, dpi, romega - deflection, fx, fy)[0]
    elif f == 61.0:
        q_fz1 = math.sqrt((p[VERTICAL_STIFFNESS] * r0 / fnom) ** 2 - 4.0 * p[Q_FZ2])
        z = deflection / r0
        fz = ((1.0 + p[Q_V2] * (r0 / p[LONGVL]) * abs(omega) - (p[Q_FCX] * fx / fnom) ** 2
               - (p[Q_FCY] * fy / fnom) ** 2) * (1.0 + p[PFZ1] * dpi)
              * (q_fz1 * z + p[Q_FZ2] * z * z) * fnom)
    else:
        fz = p[VERTICAL_STIFFNESS] * deflection
    fz += p[VERTICAL_DAMPING] * deflection_rate
    if not fz > 0.0:
        return 0.0
    return fz
