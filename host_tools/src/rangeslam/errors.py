"""The exception tree of the host tools: every user-facing failure is a RangeslamError."""


class RangeslamError(Exception):
    """Base of every error the command line reports as a clear message and a non-zero exit."""


class InputError(RangeslamError):
    """A file or argument given by the user is missing, malformed or inconsistent."""


class NativeError(RangeslamError):
    """A native program (the C core or a C++ tool) failed or is not built."""
