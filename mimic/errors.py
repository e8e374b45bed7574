"""Errors the engine reports to whoever submitted the work."""


class ConfigError(ValueError):
    """The configuration cannot run, for a reason the run itself found (a clip that does not
    load, a fall body the character lacks, expert data of the wrong width). `field` is the
    dotted config path to blame, e.g. "env.kwargs" or "algo.expert.path"."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field, self.message = field, message
