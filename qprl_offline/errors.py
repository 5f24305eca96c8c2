"""User-facing errors: one exception type whose message names the thing and the fix."""


class QPRLError(Exception):
    """A mistake in user input (a path, an id, a config, a file).

    The command line prints the message as one paragraph, without a traceback.
    """
