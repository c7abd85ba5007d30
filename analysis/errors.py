"""The one exception type for bad input: the command line prints it and exits with its code."""


class AnalysisError(Exception):
    """Bad input (a missing file, a file that is not an evowalk log, bad arguments), or a failed
    evowalk command; `exit_code` is 2 for bad input, 1 for a failure."""

    def __init__(self, message, exit_code=2):
        super().__init__(message)
        self.exit_code = exit_code
