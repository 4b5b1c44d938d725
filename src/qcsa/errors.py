"""The root of the package's errors: every error ``qcsa`` raises on bad input or a broken environment derives from
:class:`QcsaError`, so a caller (a workflow script, the online admitter's user) can catch them all at once.

Each one also keeps the built-in type it always had (ValueError for bad input, RuntimeError for a broken run),
so existing ``except ValueError`` clauses still see them.
"""


class QcsaError(Exception):
    """Bad input qcsa can name (a file, a config key, a keyframe id) or a run it cannot complete."""
