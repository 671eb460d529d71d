"""Offline analysis of runs and bags: figures (matplotlib lives here only)."""
