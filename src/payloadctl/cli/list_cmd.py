"""``payloadctl list``: the registered plants, controllers and scenarios, one line each."""

from __future__ import annotations


def add_parser(subparsers) -> None:
    """Register ``list``."""
    p = subparsers.add_parser("list", help="list plants, controllers and scenarios")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print every registry entry as ``kind  name  description``."""
    from ..registry import descriptions

    for kind, entries in descriptions().items():
        width = max(len(name) for name in entries)
        for name, text in entries.items():
            print(f"{kind[:-1]:<10}  {name:<{width}}  {text}")
    return 0
