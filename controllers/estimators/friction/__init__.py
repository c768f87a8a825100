"""Road-friction estimators per wheel (seed 000 sections 2-3), each publishing ``mu`` (4,).

- :mod:`.ukf`: one UKF, conventional (fixed noise) or Sage-Husa adaptive (eqs 14-16);
- :mod:`.imm`: the IMM of a longitudinal and a combined AUKF (eqs 21-28).

:mod:`.model` holds the measurement models (eqs 12, 13 on eqs 1-5 with the ECU's Magic
Formula), :mod:`.filters` the filterpy filters around them, :mod:`.lateral` the lateral
velocity they use without a sideslip input, :mod:`.plugin` what the plug-ins share.
"""
