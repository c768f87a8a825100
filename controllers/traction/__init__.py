"""Traction and slip controllers (ECU side)."""
