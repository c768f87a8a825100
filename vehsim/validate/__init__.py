"""The validation suite (issue 4): the plant against independent references, with a report.

    from vehsim.validate import run_suite, main
    results = run_suite(quick=True)          # list[CheckResult]
    main(Path("runs/validate"), quick=False)  # writes report.md + PNGs, returns 0 if all pass

Checks (each states its reference and tolerance in its CheckResult), one module each:

1. :mod:`~vehsim.validate.planar7_check`: 14-DOF (stiff suspension, tyres without camber) vs
   the 7-DOF planar model of seed 000 (vehsim.reference.planar7) on seed 000's manoeuvres: yaw
   rate, ay, sideslip, speed within 5 % normalised RMS (RMS of the difference / peak
   |reference|); the nominal suspension is reported, not judged.
2. :mod:`~vehsim.validate.quarter_car`: ``quarter_car_ref`` over a sinusoidal road, the
   front-left corner's sprung point vs seed 002's quarter car (vehsim.reference.quarter_car):
   body resonance 1.05 +/- 0.05 Hz, wheel hop (|zu/z0| peak) 11.2 +/- 0.6 Hz, |zs/z0| within
   5 % up to 15 Hz.
3. :mod:`~vehsim.validate.acceleration`: 0-60 mph of the Tesla Roadster and the Nissan Leaf
   (seed 002 section 3.2.3), built from published data, within 5 % of the published range; the
   plant within 3 % of an independent 1-D launch model (vehsim.reference.launch) on the same
   inputs. Seed 002's own inputs are reported (see ACCEL_NOTES).
4. :mod:`~vehsim.validate.linear_range`: linear range at 80 km/h: fitted yaw-rate natural
   frequency and damping within 10 % of the bicycle model, steady yaw gain within 5 %.
5. :mod:`~vehsim.validate.coastdown`: coast-down from 100 km/h: deceleration within 2 % of drag
   + rolling resistance over the effective mass (vehsim.reference.coastdown).
6. :mod:`~vehsim.validate.energy`: energy balance of a coasting, steered run within 1 %
   (vehsim.reference.energy).

:mod:`~vehsim.validate.harness` holds what the checks share (result records, the manoeuvres and
test drivers, plant runs), :mod:`~vehsim.validate.plots` the PNG plots and
:mod:`~vehsim.validate.report` the suite, the report and :func:`main`.
"""

from vehsim.validate.harness import CheckResult, Row
from vehsim.validate.report import CHECKS, main, run_suite, write_report

__all__ = ["CHECKS", "CheckResult", "Row", "main", "run_suite", "write_report"]
