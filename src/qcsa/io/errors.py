"""The format errors of pipeline files: one base class, one subclass per kind of file."""

from qcsa.errors import QcsaError


class QcsaFormatError(QcsaError, ValueError):
    """A file the pipeline reads does not follow its format; the message names the file."""


class SequenceFormatError(QcsaFormatError):
    """A sequence file or a data source's file does not follow the expected format; the message names the file."""
