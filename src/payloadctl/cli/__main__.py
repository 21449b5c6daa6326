"""``python -m payloadctl.cli``: the same as ``python -m payloadctl``."""

from . import entry

entry()
