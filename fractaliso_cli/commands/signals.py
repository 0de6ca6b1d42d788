"""SIGTERM (e.g. from a batch system) as an exception, so that a run stops cleanly."""


class Terminated(Exception):
    """SIGTERM, turned into an exception so that the run stops cleanly; finished chunks are
    already in the checkpoint."""


def on_sigterm(signum, frame):
    raise Terminated()
