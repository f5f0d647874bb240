"""Type stubs of the Rust extension module `stylewarp._core`."""

__version__: str

class StylewarpError(ValueError):
    """Base class of stylewarp's errors."""

class InvalidInputError(StylewarpError):
    """Empty, non-finite, wrongly shaped or out-of-range input."""

class InfeasibleAlignmentError(StylewarpError):
    """The window or step rule admits no warping path."""
