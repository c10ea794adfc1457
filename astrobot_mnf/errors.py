"""Exceptions that mark bad user input.

Everything raised for bad input derives from :class:`InputError`; the CLI turns it
into a one-line message on stderr and exit code 2, never a traceback.
"""


class InputError(ValueError):
    """Bad user input: a file, an option or a value that cannot be used.

    Parameters
    ----------
    message : str
        What is wrong, naming the field and the bad value.
    source : str, optional
        The file (or other origin) the input came from; prefixed to the message.
    """

    def __init__(self, message: str, source: str | None = None):
        self.source = source
        self.detail = message
        super().__init__(f"{source}: {message}" if source else message)


class LayoutError(InputError):
    """A layout file or layout object is invalid."""


class TargetsError(InputError):
    """A targets file is invalid."""
