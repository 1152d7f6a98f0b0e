"""Figures of a plan and of a coordinated fleet plan (matplotlib, imported lazily)."""
