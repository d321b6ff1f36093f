"""Simulated SEA modules (the module firmware model) over physics backends."""
