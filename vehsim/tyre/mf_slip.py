"""Magic Formula forces: input handling, pure slip Fx0 / Fy0 and the combined-slip weights.

One function per section of MFeval 4.3.1 (``parseInputs``, ``calculateBasic``,
``calculateFx0``, ``calculateFy0``, ``calculateFx``, ``calculateFy``), as Project Chrono's
``ChPac02Tire::CalcFxyMz`` splits them; equation numbers are Pacejka (2012) ``4.E..``.
Scalars in, scalars out: :func:`vehsim.tyre.magic_formula.steady_state` chains them.
"""

from __future__ import annotations

import math

from .mf_base import EPS, PI, clamp, export_indices, mf_jit, mf_section, sign, sign1

export_indices(globals())  # PCX1 = ..., FNOMIN = ...


# --------------------------------------------------------------------------
# Inputs
# --------------------------------------------------------------------------
@mf_section
def low_speed_reduction(vx, vxlow):
    """MFeval's low-speed handling: (|Vx| <= VXLOW, reductionSmooth, linear reduction)."""
    if abs(vx) <= vxlow:
        wvlow = 0.5 * (1.0 + math.cos(PI * (vx / vxlow)))
        return True, 1.0 - wvlow, abs(vx / vxlow)
    return False, 1.0, 1.0


@mf_section
def decode_use_mode(use_mode):
    """MFeval useMode digits: (valid, limits on, alpha* and gamma*, turn slip)."""
    hundreds = use_mode // 100
    tens = (use_mode - hundreds * 100) // 10
    units = use_mode - hundreds * 100 - tens * 10
    valid = 1 <= hundreds <= 2 and 1 <= tens <= 2 and 1 <= units <= 2
    return valid, hundreds == 1, tens == 2, units == 2


@mf_section
def parse_inputs(p, fz, kappa, alpha, gamma, phit, vx, pressure, limits):
    """MFeval parseInputs: the pressure (<= 0 or NaN: INFLPRES) and, with limits on (useMode
    1xx), the low-speed scaling and the file's ranges.

    Returns (fz, fz_low, kappa, kappa_out, alpha, gamma, phit, pr, low, rs, rlin_k): ``fz``
    limited to FZMAX, ``fz_low`` also raised to FZMIN, ``kappa_out`` the low-speed scaled
    kappa before its range limit (MFeval's kappa output), ``low`` whether |Vx| <= VXLOW,
    ``rs`` reductionSmooth and ``rlin_k`` = d(kappa used)/d(kappa given).
    """
    pr = pressure if pressure > 0.0 else p[INFLPRES]
    if not limits:
        return fz, fz, kappa, kappa, alpha, gamma, phit, pr, False, 1.0, 1.0
    phit = phit * math.cos(alpha)            # MFeval, empirically
    vxlow = p[VXLOW]
    low, rs, rlin = low_speed_reduction(vx, vxlow)
    kappa_out = kappa
    rlin_k = 1.0
    if low:
        kappa_out = kappa * rlin
        phit = phit * rlin
        rlin_k = rlin
    vsy = math.tan(alpha) * vx
    if vx < 0.0:
        phit = -phit
    speed_sum = abs(vx) + abs(vsy)
    if speed_sum < vxlow:
        alpha = alpha * (speed_sum / vxlow)
    alpha = clamp(alpha, p[ALPMIN], p[ALPMAX])
    gamma = clamp(gamma, p[CAMMIN], p[CAMMAX])
    if fz > p[FZMAX]:
        fz = p[FZMAX]
    fz_low = fz
    if fz < p[FZMIN]:
        fz_low = p[FZMIN]
    pr = clamp(pr, p[PRESMIN], p[PRESMAX])
    kappa = clamp(kappa_out, p[KPUMIN], p[KPUMAX])
    return fz, fz_low, kappa, kappa_out, alpha, gamma, phit, pr, low, rs, rlin_k


@mf_section
def turn_slip_spin(p, dfz, alpha, gamma, phit, vx, omega):
    """Spin phi [1/m] of turn slip and camber (4.75, 4.76) and epsilon_gamma (4.90)."""
    epsilong = p[PECP1] * (1.0 + p[PECP2] * dfz)                                    # (4.90)
    vsy_t = -math.tan(alpha) * abs(vx)
    vcp = math.sqrt(vx * vx + vsy_t * vsy_t)
    if abs(vx) < p[VXLOW]:
        vcp = p[VXLOW] * sign1(vx)                                                  # singularity protection p. 184
    psi_dot = -phit * vcp                                                           # (4.75)
    phi = (1.0 / vcp) * (psi_dot - (1.0 - epsilong) * omega * math.sin(gamma))      # (4.76)
    return phi, epsilong


@mf_section
def slip_basics(alpha, gamma, vx, use_as):
    """MFeval calculateBasic: (alpha*, gamma*, alpha') (4.E3, 4.E4, 4.E6)."""
    vcy = math.tan(alpha) * abs(vx)                                                 # (2.12), (4.E3)
    vc = math.sqrt(vx * vx + vcy * vcy)
    if use_as:
        alpha_s = math.tan(alpha) * sign(vx)                                        # (4.E3)
        gamma_s = math.sin(gamma)                                                   # (4.E4)
    else:
        alpha_s = alpha
        gamma_s = gamma
    vc_p = vc + EPS * sign1(vc)                                                     # (4.E6a)
    alpha_p = math.acos(vx / vc_p)                                                  # (4.E6)
    return alpha_s, gamma_s, alpha_p


# --------------------------------------------------------------------------
# Pure slip
# --------------------------------------------------------------------------
@mf_section
def pure_fx(p, fz, kappa, gamma, vx, dfz, dpi, lmux, phi, turnslip, low, rs, limits, rlin_k):
    """Pure longitudinal force Fx0 (4.E9-4.E18); MFeval calculateFx0.

    Returns (Fx0, dFx0/dkappa, mux, Kxk); ``rlin_k`` is the low-speed scaling of kappa
    (chain rule of the derivative).
    """
    zeta1 = 1.0
    if turnslip:
        bxp = p[PDXP1] * (1.0 + p[PDXP2] * dfz) * math.cos(math.atan(p[PDXP3] * kappa))  # (4.106)
        zeta1 = math.cos(math.atan(bxp * p[UNLOADED_RADIUS] * phi))                  # (4.105)
    cx = p[PCX1] * p[LCX]                                                           # (4.E11)
    mux = ((p[PDX1] + p[PDX2] * dfz) * (1.0 + p[PPX3] * dpi + p[PPX4] * dpi * dpi)
           * (1.0 - p[PDX3] * gamma * gamma) * lmux)                                # (4.E13)
    if fz == 0.0:
        mux = 0.0
    dx = mux * fz * zeta1                                                           # (4.E12)
    kxk = (fz * (p[PKX1] + p[PKX2] * dfz) * math.exp(p[PKX3] * dfz)
           * (1.0 + p[PPX1] * dpi + p[PPX2] * dpi * dpi) * p[LKX])                  # (4.E15)
    bx = kxk / (cx * dx + EPS * sign1(dx))                                          # (4.E16)
    shx = (p[PHX1] + p[PHX2] * dfz) * p[LHX]                                        # (4.E17)
    svx = fz * (p[PVX1] + p[PVX2] * dfz) * p[LVX] * lmux * zeta1                    # (4.E18)
    if low:
        svx *= rs
        shx *= rs
    kappax = kappa + shx                                                            # (4.E10)
    ex = (p[PEX1] + p[PEX2] * dfz + p[PEX3] * dfz * dfz) * (1.0 - p[PEX4] * sign(kappax)) * p[LEX]  # (4.E14)
    if limits and ex > 1.0:
        ex = 1.0
    xx = bx * kappax
    phx = xx - ex * (xx - math.atan(xx))
    fx0 = dx * math.sin(cx * math.atan(phx)) + svx                                  # (4.E9)
    # d(4.E9)/dkappa by the chain rule.
    dfx0 = (dx * math.cos(cx * math.atan(phx)) * cx / (1.0 + phx * phx)
            * (1.0 - ex * (1.0 - 1.0 / (1.0 + xx * xx))) * bx * rlin_k)
    if vx < 0.0:
        fx0 = -fx0
        dfx0 = -dfx0
    return fx0, dfx0, mux, kxk


@mf_jit
def pure_fy(p, fz, alpha, alpha_s, gamma_s, vx, dfz, dpi, lmuy, phi, epsilong,
            turnslip, low, rs, limits, use_as, is52):
    """Pure lateral force Fy0 (4.E19-4.E30); MFeval calculateFy0.

    Returns (Fy0, muy, Kya, Kyg0, SHy, SVy, By, Cy, zeta2).
    """
    fz0p = p[LFZO] * p[FNOMIN]                                   # (4.E1)
    r0 = p[UNLOADED_RADIUS]
    zeta2 = 1.0
    zeta3 = 1.0
    if turnslip:
        zeta3 = math.cos(math.atan(p[PKYP1] * r0 * r0 * phi * phi))                  # (4.79)
        byp = p[PDYP1] * (1.0 + p[PDYP2] * dfz) * math.cos(math.atan(p[PDYP3] * math.tan(alpha)))  # (4.78)
        zeta2 = math.cos(math.atan(byp * (r0 * abs(phi) + p[PDYP4] * math.sqrt(r0 * abs(phi)))))  # (4.77)

    kya = (p[PKY1] * fz0p * (1.0 + p[PPY1] * dpi) * (1.0 - p[PKY3] * abs(gamma_s))
           * math.sin(p[PKY4] * math.atan((fz / fz0p) / ((p[PKY2] + p[PKY5] * gamma_s * gamma_s) * (1.0 + p[PPY2] * dpi))))
           * zeta3 * p[LKY])                                                            # (4.E25)
    svyg = fz * (p[PVY3] + p[PVY4] * dfz) * gamma_s * p[LKYC] * lmuy * zeta2            # (4.E28)
    if is52:
        # MF 5.2 (TNO equation manual)
        kya0 = p[PKY1] * fz0p * math.sin(p[PKY4] * math.atan(fz / (p[PKY2] * fz0p))) * p[LKYC]
        kyg0 = (p[PHY3] * kya0 + fz * (p[PVY3] + p[PVY4] * dfz)) * p[LKYC]
    else:
        kyg0 = fz * (p[PKY6] + p[PKY7] * dfz) * (1.0 + p[PPY5] * dpi) * p[LKYC]        # (4.E30)

    zeta0 = 1.0
    zeta4 = 1.0
    if turnslip:
        kya0 = (p[PKY1] * fz0p * (1.0 + p[PPY1] * dpi)
                * math.sin(p[PKY4] * math.atan((fz / fz0p) / (p[PKY2] * (1.0 + p[PPY2] * dpi)))) * zeta3 * p[LKY])
        kya_p = kya + EPS * sign1(kya)                                                 # (4.E39)
        kyao_p = kya0 + EPS * sign1(kya0)
        chyp = p[PHYP1]                                                                  # (4.85)
        dhyp = (p[PHYP2] + p[PHYP3] * dfz) * sign(vx)                                   # (4.86)
        ehyp = p[PHYP4]                                                                  # (4.87)
        if limits and ehyp > 1.0:
            ehyp = 1.0
        kyrp0 = kyg0 / (1.0 - epsilong)                                                  # (4.89)
        bhyp = kyrp0 / (chyp * dhyp * kyao_p)                                            # (4.88)
        x = bhyp * r0 * phi
        shyp = dhyp * math.sin(chyp * math.atan(x - ehyp * (x - math.atan(x)))) * sign(vx)  # (4.80)
        zeta0 = 0.0                                                                      # (4.83)
        zeta4 = 1.0 + shyp - svyg / kya_p                                                # (4.84)

    if is52:
        shy = (p[PHY1] + p[PHY2] * dfz) * p[LHY] + p[PHY3] * gamma_s * p[LKYC]
    else:
        shy = ((p[PHY1] + p[PHY2] * dfz) * p[LHY]
               + ((kyg0 * gamma_s - svyg) / (kya + EPS * sign1(kya))) * zeta0 + zeta4 - 1.0)  # (4.E27)
    svy = fz * (p[PVY1] + p[PVY2] * dfz) * p[LVY] * lmuy * zeta2 + svyg                 # (4.E29)
    if low:
        svy *= rs
        shy *= rs

    alphay = alpha_s + shy                                                               # (4.E20)
    cy = p[PCY1] * p[LCY]                                                                # (4.E21)
    muy = ((p[PDY1] + p[PDY2] * dfz) * (1.0 + p[PPY3] * dpi + p[PPY4] * dpi * dpi)
           * (1.0 - p[PDY3] * gamma_s * gamma_s) * lmuy)                                 # (4.E23)
    dy = muy * fz * zeta2                                                                # (4.E22)
    ey = ((p[PEY1] + p[PEY2] * dfz)
          * (1.0 + p[PEY5] * gamma_s * gamma_s - (p[PEY3] + p[PEY4] * gamma_s) * sign1(alphay)) * p[LEY])  # (4.E24)
    if limits and ey > 1.0:
        ey = 1.0
    by = kya / (cy * dy + EPS * sign1(dy))                                             # (4.E26)
    x = by * alphay
    fy0 = dy * math.sin(cy * math.atan(x - ey * (x - math.atan(x)))) + svy               # (4.E19)
    if use_as and vx < 0.0:
        fy0 = -fy0
    if fz == 0.0:
        muy = 0.0
    return fy0, muy, kya, kyg0, shy, svy, by, cy, zeta2


# --------------------------------------------------------------------------
# Combined slip
# --------------------------------------------------------------------------
@mf_section
def cosine_weight(b, c, e, slip, shift):
    """The combined-slip weighting function G = cos(C atan(B s - E (B s - atan(B s)))) at the
    shifted slip s = ``slip``, divided by its value at s = ``shift`` (4.E51/4.E52, 4.E59/4.E60)."""
    x0 = b * shift
    g0 = math.cos(c * math.atan(x0 - e * (x0 - math.atan(x0))))
    x = b * slip
    return math.cos(c * math.atan(x - e * (x - math.atan(x)))) / g0


@mf_section
def gxa_weight(p, kappa, alpha_s, gamma_s, dfz, limits):
    """Combined-slip weighting Gxa of Fx (4.E51-4.E57); Fx = Gxa Fx0 (4.E50)."""
    cxa = p[RCX1]                                                                        # (4.E55)
    exa = p[REX1] + p[REX2] * dfz                                                        # (4.E56)
    if limits and exa > 1.0:
        exa = 1.0
    shxa = p[RHX1]                                                                       # (4.E57)
    bxa = (p[RBX1] + p[RBX3] * gamma_s * gamma_s) * math.cos(math.atan(p[RBX2] * kappa)) * p[LXAL]  # (4.E54)
    alphas = alpha_s + shxa                                                              # (4.E53)
    return cosine_weight(bxa, cxa, exa, alphas, shxa)                                    # (4.E51, 4.E52)


@mf_jit
def gyk_weight(p, kappa, alpha_s, gamma_s, dfz, limits):
    """Combined-slip weighting Gyk of Fy (4.E59-4.E65)."""
    shyk = p[RHY1] + p[RHY2] * dfz                                                       # (4.E65)
    eyk = p[REY1] + p[REY2] * dfz                                                        # (4.E64)
    if limits and eyk > 1.0:
        eyk = 1.0
    cyk = p[RCY1]                                                                        # (4.E63)
    byk = ((p[RBY1] + p[RBY4] * gamma_s * gamma_s)
           * math.cos(math.atan(p[RBY2] * (alpha_s - p[RBY3]))) * p[LYKA])               # (4.E62)
    kappas = kappa + shyk                                                                # (4.E61)
    return cosine_weight(byk, cyk, eyk, kappas, shyk)                                    # (4.E59, 4.E60)


@mf_section
def kappa_induced_fy(p, fz, kappa, alpha_s, gamma_s, dfz, muy, zeta2):
    """Longitudinal-slip induced side force SVyk of combined slip (4.E66, 4.E67)."""
    dvyk = (muy * fz * (p[RVY1] + p[RVY2] * dfz + p[RVY3] * gamma_s)
            * math.cos(math.atan(p[RVY4] * alpha_s)) * zeta2)                            # (4.E67)
    return dvyk * math.sin(p[RVY5] * math.atan(p[RVY6] * kappa)) * p[LVYKA]              # (4.E66)
