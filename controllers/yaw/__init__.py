"""Yaw-stability controllers (seeds 000, 001, 003): upper layers that produce a chassis demand."""
