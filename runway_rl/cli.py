"""Command-line entry points: a configuration error is one line on stderr and exit status 2.

A configuration error is an unknown key or option, a value of the wrong type (Hydra /
OmegaConf at composition), a value out of range (``ConfigError``) or a run directory that
cannot be resumed (``CheckpointError``) or a device this machine lacks. It prints
``error: KEY ... (allowed ...)`` — one line naming the key and what it accepts — and
exits with status 2; with
``HYDRA_FULL_ERROR=1`` the traceback is shown instead. Any other exception keeps its
traceback (status 1).

* ``run_hydra(main)`` runs a ``@hydra.main`` function (train, evaluate);
* ``ArgumentParser`` / ``run_argparse(main)`` do the same for the argparse CLIs.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from omegaconf import OmegaConf

USAGE_ERROR = 2


def task_name(default, run=None, checkpoint=None, guidance="learned") -> str:
    """The task of a trained run: ``name`` in the config.yaml of ``checkpoint or run`` (a run
    directory, its policy file or a checkpoint directory inside it), else ``default``; also
    ``default`` for a classical ``guidance`` (it flies ``+experiment=``'s task). Registered
    as the resolver ``${task_name:...}`` (``training/schema.py``) that names the output
    directories of evaluate and guide, so that ``run=results/outdoor2q`` writes under ``outputs/.../outdoor2q/``."""
    src = checkpoint or run
    if src is None or guidance not in ("learned", "rollout"):  # rollout: over the run's policy
        return str(default)
    path = Path(str(src))
    from runway_rl.training.ensemble_file import ensemble_members, is_ensemble

    if is_ensemble(path):  # its task is its first member's
        try:
            path = ensemble_members(path)[0]
        except (ValueError, IndexError, OSError):  # the CLI reports it when it loads the run
            return str(default)
    for parent in (path, *path.parents[:2]):  # run dir, policy file, checkpoints/latest
        conf = parent / "config.yaml"
        if parent.is_dir() and conf.is_file():
            try:
                return str(OmegaConf.load(conf).get("name") or default)
            except Exception:  # noqa: BLE001 (a broken file: the CLI reports it when it loads the run)
                return str(default)
    return str(default)


def config_error_message(err: BaseException) -> str | None:
    """The one-line message of a configuration error, or None if ``err`` is not one."""
    from hydra.errors import HydraException, MissingConfigException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    if _is_project_error(err):
        return _one_line(str(err))
    if isinstance(err, MissingConfigException):  # an unknown option of a config group
        return _missing_option(str(err))
    if isinstance(err, OverrideParseException):
        return f"bad override syntax: {_one_line(str(err).splitlines()[0])}"
    cause = err.__cause__ if isinstance(err, HydraException) else err
    if isinstance(cause, OmegaConfBaseException):  # unknown key, wrong type
        return _omegaconf_message(cause)
    if isinstance(err, HydraException) and "override" in str(err).lower():
        return _one_line(str(err))
    return None


# the project's own configuration errors, (module, class): looked up in sys.modules, so that
# classifying an error never imports torch (an instance implies that its module is loaded)
_PROJECT_ERRORS = (("runway_rl.training.config_error", "ConfigError"),
                   ("runway_rl.training.checkpoint_marker", "CheckpointError"),
                   ("runway_rl.training.devices", "DeviceUnavailable"))


def _is_project_error(err: BaseException) -> bool:
    for module, name in _PROJECT_ERRORS:
        mod = sys.modules.get(module)
        if mod is not None and isinstance(err, getattr(mod, name)):
            return True
    return False


def _one_line(msg: str) -> str:
    return " ".join(part.strip() for part in msg.strip().splitlines() if part.strip())


def _missing_option(msg: str) -> str:
    what = re.search(r"Could not find '([^']+)'", msg)
    options = re.findall(r"^\t(\S+)$", msg.split("Config search path")[0], flags=re.MULTILINE)
    if what and "/" in what.group(1):
        group, name = what.group(1).rsplit("/", 1)
        return f"{group}={name}: unknown option (known: {', '.join(options)})"
    return _one_line(msg.split("Config search path")[0])


def _omegaconf_message(err) -> str:
    key = getattr(err, "full_key", None) or getattr(err, "key", None) or "?"
    first = str(err).splitlines()[0] if str(err) else type(err).__name__
    obj = getattr(err, "object_type", None)
    if first.startswith("Key ") and " not in " in first and dataclasses.is_dataclass(obj):
        known = ", ".join(f.name for f in dataclasses.fields(obj))
        return f"{key}: unknown key (known: {known})"
    return f"{key}: {first}"


def _report(msg: str) -> NoReturn:
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(USAGE_ERROR)


class _HeldJobError:
    """stderr, except Hydra's "Error executing job with overrides: [...]" line, which is
    held back until we know whether the error is a configuration error (then dropped)."""

    PREFIX = "Error executing job with overrides:"

    def __init__(self, stream):
        self.stream, self.held = stream, []

    def write(self, text: str) -> int:
        if text.startswith(self.PREFIX):
            self.held.append(text)
            return len(text)
        return self.stream.write(text)

    def __getattr__(self, name: str):  # flush, fileno, isatty, encoding, ...
        return getattr(self.stream, name)


def run_hydra(main: Callable[[], Any]) -> Any:
    """Call the ``@hydra.main`` function ``main``; a configuration error → one line, exit 2."""
    full = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra re-raises instead of printing: we report
    stderr = sys.stderr
    sys.stderr = held = _HeldJobError(stderr)
    try:
        return main()
    except Exception as err:
        msg = None if full == "1" else config_error_message(err)
        sys.stderr = stderr
        if msg is not None:
            _report(msg)
        stderr.writelines(held.held)
        raise
    finally:
        sys.stderr = stderr
        if full is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = full


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are one ``error: ...`` line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        _report(f"{self.prog}: {message}")


def run_argparse(main: Callable[[], Any], user_errors: tuple = (ValueError, FileNotFoundError)
                 ) -> Any:
    """Call an argparse CLI's ``main``; ``user_errors`` (bad inputs) → one line, exit 2."""
    try:
        return main()
    except user_errors as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        _report(_one_line(str(err)))


__all__ = ["USAGE_ERROR", "ArgumentParser", "config_error_message", "run_argparse", "run_hydra",
           "task_name"]
