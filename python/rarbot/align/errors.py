"""Errors of the alignment package."""


class AlignDataError(ValueError):
    """Unusable data for alignment training (names the buffer/demonstration and field)."""
