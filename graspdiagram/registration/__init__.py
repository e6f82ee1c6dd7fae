"""Registering a new object from one human demonstration (seed 000, section III-A)."""
