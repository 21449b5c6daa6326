"""``python -m payloadctl``: the command-line interface."""

from .cli import entry

entry()
