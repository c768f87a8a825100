"""Study: the tyre models side by side on dry asphalt, wet asphalt and snow.

    python scenarios/tyre_models.py [--out DIR] [--tyre models/tyres/ev_225_55R17.tir]

Sweeps the slip ratio (pure longitudinal) and the slip angle (pure lateral) at 20 m/s and the
tyre's nominal load, and plots the steady-state force per unit load of every model: the Magic
Formula (the transient MF relaxes to the same curve, so it is drawn once), the Dahl tyre (in
steady state Coulomb friction at any slip), and the lumped and distributed LuGre tyres with
the road's parameter set (lateral stiffness fitted to the tyre, as runs use it). One PNG per road and a combined figure; the peak mu and the slip at
the peak are printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vehsim.paths import MODELS_DIR  # noqa: E402
from vehsim.tyre.dahl import dahl_tyre_steady  # noqa: E402
from vehsim.tyre.lugre import load_lugre_sets, steady_curve  # noqa: E402
from vehsim.tyre.magic_formula import MagicFormulaTyre  # noqa: E402
from vehsim.tyre.models import lateral_lugre  # noqa: E402

ROADS = (("dry asphalt", 1.0, "dry_asphalt"), ("wet asphalt", 0.55, "wet_asphalt"), ("snow", 0.3, "snow"))
SPEED = 20.0  # m/s


def curves(tyre: MagicFormulaTyre, mu: float, lugre_set) -> dict[str, dict[str, np.ndarray]]:
    """{model: {"kappa": Fx/Fz over KAPPA, "alpha": -Fy/Fz over ALPHA}} at the nominal load."""
    fz = tyre.fnomin
    mf_x = tyre.evaluate(fz, KAPPA, 0.0, 0.0, 0.0, SPEED, use_mode=111, mu_scale_x=mu, mu_scale_y=mu)["Fx"] / fz
    mf_y = tyre.evaluate(fz, 0.0, ALPHA, 0.0, 0.0, SPEED, use_mode=111, mu_scale_x=mu, mu_scale_y=mu)["Fy"] / fz
    dahl_x = np.array([dahl_tyre_steady(mu, k * SPEED, 0.0)[0] for k in KAPPA])
    dahl_y = np.array([dahl_tyre_steady(mu, 0.0, -np.tan(a) * SPEED)[1] for a in ALPHA])
    out = {"Magic Formula (= transient MF, steady)": {"kappa": mf_x, "alpha": -mf_y},
           "Dahl": {"kappa": dahl_x, "alpha": -dahl_y}}
    for form in ("lumped", "distributed"):
        run_set = lateral_lugre(lugre_set, tyre, form == "distributed")   # as a run uses it
        out[f"LuGre {form}"] = {
            "kappa": steady_curve(run_set, form, KAPPA, vx=SPEED, direction="x"),
            "alpha": -steady_curve(run_set, form, np.tan(ALPHA), vx=SPEED, direction="y")}
    return out


KAPPA = np.linspace(-1.0, 1.0, 401)
ALPHA = np.radians(np.linspace(-20.0, 20.0, 401))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/tyre_models", help="output directory for the PNGs")
    ap.add_argument("--tyre", default=str(MODELS_DIR / "tyres" / "ev_225_55R17.tir"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tyre = MagicFormulaTyre.from_tir(args.tyre)
    sets = load_lugre_sets()
    fig, axes = plt.subplots(2, len(ROADS), figsize=(5 * len(ROADS), 8), sharex="row", sharey="row")
    for j, (road, mu, set_name) in enumerate(ROADS):
        data = curves(tyre, mu, sets[set_name])
        for name, c in data.items():
            axes[0, j].plot(KAPPA, c["kappa"], label=name)
            axes[1, j].plot(np.degrees(ALPHA), c["alpha"], label=name)
            i = np.argmax(c["kappa"])
            print(f"{road:12s} {name:40s} peak Fx/Fz {c['kappa'][i]:.3f} at kappa {KAPPA[i]:+.3f}")
        axes[0, j].set_title(f"{road}\nMF friction x {mu}, LuGre set '{set_name}'", fontsize=10)
        axes[0, j].set_xlabel("slip ratio kappa [-]")
        axes[1, j].set_xlabel("slip angle alpha [deg]")
    axes[0, 0].set_ylabel("Fx / Fz [-]")
    axes[1, 0].set_ylabel("-Fy / Fz [-]")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.axvline(0.0, color="k", lw=0.5)
    axes[0, -1].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"Tyre models, steady state at {SPEED:.0f} m/s and Fz = {tyre.fnomin:.0f} N ({tyre.name})")
    fig.tight_layout()
    path = out / "tyre_models.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
