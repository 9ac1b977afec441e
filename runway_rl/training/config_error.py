"""``ConfigError``, in a module of its own that imports nothing: a CLI can raise it, and
``runway_rl.cli`` report it in one line, before torch and TorchRL load."""


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key."""


__all__ = ["ConfigError"]
