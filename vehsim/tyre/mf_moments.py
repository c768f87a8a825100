"""Magic Formula moments: overturning Mx, rolling resistance My, aligning moment Mz.

MFeval 4.3.1's ``calculateMx``, ``calculateMy``, ``calculateMz0`` / ``calculateMz`` (and
Project Chrono's ``ChPac02Tire::CalcMx`` / ``CalcMy``), with the TNO and paper variants
MFeval picks (Besselink, Schmeitz & Pacejka 2010: A48, A54-A60).  Scalars in, scalars out.
"""

from __future__ import annotations

import math

from .mf_base import PI, export_indices, mf_section, sign

export_indices(globals())  # PCX1 = ..., FNOMIN = ...


@mf_section
def overturning_moment(p, fz, fy, gamma, dpi):
    """Overturning moment Mx (TNO manual / 4.E69; Besselink draft eqn 49 with both sets)."""
    r0 = p[UNLOADED_RADIUS]
    fnom = p[FNOMIN]
    fzx = fz
    if fzx < p[FZMIN]:
        fzx = fzx * (fzx / p[FZMIN]) ** 2          # MFeval, empirically
    if ((p[QSX12] != 0.0 or p[QSX13] != 0.0 or p[QSX14] != 0.0) and
            (p[QSX1] != 0.0 or p[QSX2] != 0.0 or p[QSX3] != 0.0 or p[QSX4] != 0.0 or p[QSX5] != 0.0
             or p[QSX6] != 0.0 or p[QSX7] != 0.0 or p[QSX8] != 0.0 or p[QSX9] != 0.0
             or p[QSX10] != 0.0 or p[QSX11] != 0.0)):
        # both parameter sets: Besselink draft paper eqn (49)
        return (r0 * fzx * p[LMX] * (p[QSX1] * p[LVMX] - p[QSX2] * gamma * (1.0 + p[PPMX1] * dpi)
                                     - p[QSX12] * gamma * abs(gamma) + p[QSX3] * fy / fnom
                                     + p[QSX4] * math.cos(p[QSX5] * math.atan((p[QSX6] * fzx / fnom) ** 2))
                                     * math.sin(p[QSX7] * gamma + p[QSX8] * math.atan(p[QSX9] * fy / fnom))
                                     + p[QSX10] * math.atan(p[QSX11] * fzx / fnom) * gamma)
                + r0 * fy * p[LMX] * (p[QSX13] + p[QSX14] * abs(gamma)))
    return (r0 * fzx * p[LMX] * (p[QSX1] * p[LVMX] - p[QSX2] * gamma * (1.0 + p[PPMX1] * dpi)
                                 + p[QSX3] * (fy / fnom)
                                 + p[QSX4] * math.cos(p[QSX5] * math.atan((p[QSX6] * (fzx / fnom)) ** 2))
                                 * math.sin(p[QSX7] * gamma + p[QSX8] * math.atan(p[QSX9] * (fy / fnom)))
                                 + p[QSX10] * math.atan(p[QSX11] * (fzx / fnom)) * gamma)
            + r0 * p[LMX] * (fy * (p[QSX13] + p[QSX14] * abs(gamma)) - fzx * p[QSX12] * gamma * abs(gamma)))


@mf_section
def rolling_resistance(p, fz, fx, vx, kappa, gamma, pr, is52):
    """Rolling resistance moment My (A48 / 4.E70) at the given (unlimited) Fz, Vx, kappa,
    with MFeval's reverse and low-speed / standstill handling."""
    r0 = p[UNLOADED_RADIUS]
    fnom = p[FNOMIN]
    fzy = fz
    if fzy < p[FZMIN]:
        fzy = fzy * (fzy / p[FZMIN])               # MFeval, empirically
    v0 = p[LONGVL]
    if is52:
        my = -r0 * fzy * p[LMY] * (p[QSY1] + p[QSY2] * (fx / fnom) + p[QSY3] * abs(vx / v0)
                                   + p[QSY4] * (vx / v0) ** 4)
    else:
        my = (-r0 * fnom * p[LMY] * (p[QSY1] + p[QSY2] * (fx / fnom) + p[QSY3] * abs(vx / v0)
                                     + p[QSY4] * (vx / v0) ** 4
                                     + (p[QSY5] + p[QSY6] * (fzy / fnom)) * gamma * gamma)
              * ((fzy / fnom) ** p[QSY7] * (pr / p[NOMPRES]) ** p[QSY8]))                # (A48)
    if vx < 0.0:
        my = -my
    if vx == 0.0:
        return 0.0
    # low-speed / standstill reduction (MFeval, empirically)
    high_lim = p[VXLOW] / abs(vx) - 1.0
    low_lim = -1.0 - p[VXLOW] - high_lim
    if kappa >= low_lim and kappa <= high_lim:
        red = (0.5 * PI) * (kappa + 1.0) / (high_lim + 1.0)   # interpolate (-1, 0) .. (high_lim, pi/2)
        my = my * math.sin(red)
    if kappa < low_lim:
        my = -my
    return my


@mf_section
def trail_coefficients(p, fzm, dfz, dpi, gamma, gamma_s, alpha_s, lmuy, fz0p, phi, turnslip, limits):
    """Pneumatic trail t of Mz0: (Dt, Bt, Ct, Et, alpha_t) (4.E34, 4.E35, 4.E41, 4.E44, A58, A60)."""
    r0 = p[UNLOADED_RADIUS]
    sht = p[QHZ1] + p[QHZ2] * dfz + (p[QHZ3] + p[QHZ4] * dfz) * gamma_s                  # (4.E35)
    alphat = alpha_s + sht                                                              # (4.E34)
    zeta5 = 1.0
    if turnslip:
        zeta5 = math.cos(math.atan(p[QDTP1] * r0 * phi))                                # (4.91)
    dt = ((p[QDZ1] + p[QDZ2] * dfz) * (1.0 - p[PPZ1] * dpi) * (1.0 + p[QDZ3] * gamma + p[QDZ4] * gamma * gamma)
          * fzm * (r0 / fz0p) * p[LTR] * zeta5)                                         # (A60)
    bt = ((p[QBZ1] + p[QBZ2] * dfz + p[QBZ3] * dfz * dfz) * (1.0 + p[QBZ4] * gamma + p[QBZ5] * abs(gamma))
          * p[LKY] / lmuy)                                                              # (A58)
    ct = p[QCZ1]                                                                        # (4.E41)
    et = ((p[QEZ1] + p[QEZ2] * dfz + p[QEZ3] * dfz * dfz)
          * (1.0 + (p[QEZ4] + p[QEZ5] * gamma_s) * (2.0 / PI) * math.atan(bt * ct * alphat)))  # (4.E44)
    if limits and et > 1.0:
        et = 1.0
    return dt, bt, ct, et, alphat


@mf_section
def residual_coefficients(p, fzm, dfz, dpi, gamma, gamma_s, alpha_s, vx, lmuy, by, cy, muy, gyk,
                          zeta2, fz0p, phi, phit, epsilong, turnslip):
    """Residual torque Mzr of Mz0: (Dr, Br, Cr) (4.E45-4.E47), with the turn-slip zetas
    (4.94-4.103) when ``turnslip``."""
    r0 = p[UNLOADED_RADIUS]
    zeta0 = 1.0
    zeta2m = 1.0
    zeta6 = 1.0
    zeta7 = 1.0
    zeta8 = 1.0
    if turnslip:
        zeta0 = 0.0
        zeta2m = zeta2
        zeta6 = math.cos(math.atan(p[QBRP1] * r0 * phi))                                # (4.102)
        mzp_inf = p[QCRP1] * abs(muy) * r0 * fzm * math.sqrt(fzm / fz0p) * p[LMP]       # (4.95)
        if mzp_inf < 0.0:
            mzp_inf = 1e-6
        cdrp = p[QDRP1]                                                                 # (4.96)
        ddrp = mzp_inf / math.sin(0.5 * PI * cdrp)                                      # (4.94)
        kzgr0 = fzm * r0 * (p[QDZ8] * p[QDZ9] * dfz + (p[QDZ10] + p[QDZ11] * dfz * abs(gamma))) * p[LKZC]  # (4.99) as MFeval
        bdrp = kzgr0 / (cdrp * ddrp * (1.0 - epsilong))
        drp = ddrp * math.sin(cdrp * math.atan(bdrp * r0 * phit))
        mzp90 = mzp_inf * (2.0 / PI) * math.atan(p[QCRP2] * r0 * abs(phit)) * gyk      # (4.103)
        zeta7 = (2.0 / PI) * math.acos(mzp90 / abs(drp))
        zeta8 = 1.0 + drp

    dr = (fzm * r0 * ((p[QDZ6] + p[QDZ7] * dfz) * p[LRES] * zeta2m
                      + ((p[QDZ8] + p[QDZ9] * dfz) * (1.0 + p[PPZ2] * dpi)
                         + (p[QDZ10] + p[QDZ11] * dfz) * abs(gamma_s)) * gamma_s * p[LKZC] * zeta0)
          * lmuy * sign(vx) * math.cos(alpha_s) + zeta8 - 1.0)                          # (4.E47)
    br = (p[QBZ9] * p[LKY] / lmuy + p[QBZ10] * by * cy) * zeta6                         # (4.E45)
    cr = zeta7                                                                          # (4.E46)
    return dr, br, cr


@mf_section
def equivalent_slip(alpha, ratio, kappa):
    """Combined-slip equivalent angle atan(sqrt(tan^2 alpha + (Kxk/Kya)^2 kappa^2)) sign(alpha) (A54, A55)."""
    return math.atan(math.sqrt(math.tan(alpha) ** 2 + ratio * ratio * kappa * kappa)) * sign(alpha)


@mf_section
def aligning_moment(p, fx, fy, fy_p, svyk, kappa, gamma, dfz, alphar, trail, residual, alpha_p,
                    kxk, kya_p, low, rs, is52):
    """Combined aligning moment Mz (4.E71-4.E75, A54-A56; TNO MF 5.2 manual for 5.2 files).

    ``trail`` and ``residual`` are the tuples of :func:`trail_coefficients` and
    :func:`residual_coefficients`, ``fy_p`` = Gyk Fy0(gamma = 0) (4.E74), ``alphar`` =
    alpha* + SHf (4.E37).  Returns (Mz, t, Mzr).
    """
    dt, bt, ct, et, alphat = trail
    dr, br, cr = residual
    ratio = kxk / kya_p
    alphar_eq = equivalent_slip(alphar, ratio, kappa)                                   # (A54)
    alphat_eq = equivalent_slip(alphat, ratio, kappa)                                   # (A55)
    s = (p[UNLOADED_RADIUS] * (p[SSZ1] + p[SSZ2] * (fy / p[FNOMIN]) + (p[SSZ3] + p[SSZ4] * dfz) * gamma)
         * p[LS])                                                                       # (A56)
    mzr = dr * math.cos(cr * math.atan(br * alphar_eq))                                 # (4.E75)
    xx = bt * alphat_eq
    t = dt * math.cos(ct * math.atan(xx - et * (xx - math.atan(xx)))) * math.cos(alpha_p)  # (4.E73)
    t = t * p[LFZO]                     # TNO dteval factor (MFeval, empirically)
    if low:
        t *= rs
        mzr *= rs
    if is52:
        mz = -t * (fy - svyk) + mzr + s * fx                                           # TNO MF 5.2 manual
    else:
        mz = -t * fy_p + mzr + s * fx                                                  # (4.E71), (4.E72)
    return mz, t, mzr
