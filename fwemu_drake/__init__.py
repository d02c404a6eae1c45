"""fwemu_drake (being restructured)."""
