"""The error every reader raises for malformed input."""


class SequenceFormatError(ValueError):
    """A sequence file does not follow the expected format; the message names the file."""
