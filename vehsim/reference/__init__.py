"""Independent reference models for validating the MuJoCo plant (issue 4).

They are written from the equations of the source documents and share no code with the
plant except the tyre kernel (:mod:`vehsim.tyre.magic_formula`), so that differences come
from body and suspension dynamics, not from tyres:

* :mod:`vehsim.reference.planar7` - the 7-DOF planar model of seed 000 (eqs 1-5, 9),
  integrated with scipy's ``solve_ivp``;
* :mod:`vehsim.reference.quarter_car` - the quarter-vehicle model of seed 002
  (eqs 3.10-3.13, table 3.3) and its analytic frequency response;
* :mod:`vehsim.reference.bicycle` - the linear bicycle model's analytic transfer functions
  (built on :class:`vehsim.linear.BicycleModel`);
* :mod:`vehsim.reference.launch` - seed 002's 1-D launch (eqs 3.12-3.13) with rigid wheels;
* :mod:`vehsim.reference.coastdown` - the free-rolling deceleration of drag and rolling
  resistance over the effective mass;
* :mod:`vehsim.reference.energy` - the energy budget of a recorded coasting run (the state's
  mechanical energy against the work of the dissipative terms).
"""

from vehsim.reference.bicycle import YawTransfer, yaw_transfer
from vehsim.reference.coastdown import free_rolling_deceleration
from vehsim.reference.energy import energy_budget
from vehsim.reference.launch import rigid_wheel_launch
from vehsim.reference.planar7 import Planar7, Planar7Inputs, Planar7Params
from vehsim.reference.quarter_car import QuarterCar

__all__ = ["Planar7", "Planar7Inputs", "Planar7Params", "QuarterCar", "YawTransfer", "energy_budget",
           "free_rolling_deceleration", "rigid_wheel_launch", "yaw_transfer"]
