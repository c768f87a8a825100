"""Allocation: the only layers that turn a chassis demand into wheel torques and brake pressures."""
