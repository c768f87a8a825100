"""Vehicle-speed estimators (each publishes ``vx`` [m/s], the CG's forward speed).

- :mod:`.naive`: the mean of the four wheel speeds times the calibrated radii (the baseline).
- :mod:`.fuzzy`: seed 001's fuzzy-weighted fusion of wheel speeds and integrated acceleration.
- :mod:`.kalman`: an extended Kalman filter on wheel speeds and ax with the tyre radius as an
  estimated parameter (seed 002 section 2.5.1).

:mod:`.measurements` holds what they share: wheel speeds referred to the CG, the pitch-
compensated longitudinal acceleration, the slip each wheel's drive and brake torque imply.
"""
