"""Sub-commands: not yet written."""


def register(sub, bench_sub) -> None:
    """Adds nothing yet."""
