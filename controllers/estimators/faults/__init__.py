"""Fault estimators: what the ECU learns of actuator faults from its own signals."""
