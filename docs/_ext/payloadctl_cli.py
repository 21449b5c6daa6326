"""The command-line reference, generated from the parser ``payloadctl.cli.build_parser`` builds.

``.. payloadctl-cli::`` writes one section per sub-command (in the order of ``payloadctl.cli.COMMANDS``): its
one-line help, its description, its usage line and every option as a Sphinx ``option`` (so ``:option:`payloadctl
tune --trials``` links to it), with its metavar, choices and default. Nothing is written by hand, so an option
added to a command appears here at the next build (``tests/test_docs_site.py`` checks the built page against the
parser).
"""

from __future__ import annotations

import argparse
import re

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

_TICKS = re.compile(r"`([^`]+)`")
_SPECIAL = re.compile(r"([\\*|_\[\]`<>])")


def _text(text: str) -> str:
    """Plain help text as reST: ```x``` becomes a literal, every other markup character is escaped."""
    parts = _TICKS.split(text)
    return "".join(f"``{p}``" if i % 2 else _SPECIAL.sub(r"\\\1", p) for i, p in enumerate(parts))


def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    help_text = action.help or ""
    if "%" in help_text:
        help_text = parser._get_formatter()._expand_help(action)  # noqa: SLF001 (argparse has no public API)
    return help_text


def _signature(action: argparse.Action) -> list[str]:
    """The ``option`` directive's signatures: each option string with its metavar, or the positional's name."""
    if not action.option_strings:
        return [str(action.metavar or action.dest)]
    if action.nargs == 0:
        return list(action.option_strings)
    metavar = action.metavar or (action.dest.upper() if not action.choices else None)
    if metavar is None:
        metavar = "{" + ",".join(str(c) for c in action.choices) + "}"
    return [f"{s} {metavar}" for s in action.option_strings]


def _facts(action: argparse.Action, help_text: str) -> list[str]:
    """Required, choices, repeatable and default, each unless the help text already says it."""
    facts = []
    if action.required:
        facts.append("required")
    if action.choices and not isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
        facts.append("one of " + ", ".join(f"``{c}``" for c in action.choices))
    if isinstance(action, argparse._AppendAction) and "repeatable" not in help_text:  # noqa: SLF001
        facts.append("repeatable")
    default = action.default
    if default not in (None, False, [], argparse.SUPPRESS) and action.nargs != 0 and str(default) not in help_text:
        facts.append(f"default ``{default}``")
    return facts


def _usage(parser: argparse.ArgumentParser, width: int = 96) -> list[str]:
    """The usage line, wrapped at ``width`` characters as argparse wraps it."""
    formatter = argparse.HelpFormatter(prog=parser.prog, width=width)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)  # noqa: SLF001
    return [ln for ln in formatter.format_help().rstrip().splitlines() if ln.strip()]


def subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """``(name, one-line help, parser)`` of every sub-command, in the parser's order."""
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]  # noqa: SLF001
    helps = {a.dest: a.help or "" for a in sub._choices_actions}  # noqa: SLF001
    return [(name, helps.get(name, ""), p) for name, p in sub.choices.items()]


def options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The documented actions of a parser: all but ``--help``."""
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]  # noqa: SLF001


def reference_rst(parser: argparse.ArgumentParser) -> list[str]:
    """The reST of the whole reference."""
    lines = [".. program:: payloadctl", ""]
    for action in options(parser):
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            continue
        lines += [f".. option:: {', '.join(_signature(action))}", "", f"   {_text(_help(parser, action))}", ""]
    for name, one_line, sub in subcommands(parser):
        title = f"payloadctl {name}"
        lines += [f".. _cli-{name}:", "", title, "~" * len(title), ""]
        if one_line:
            lines += [_text(one_line[0].upper() + one_line[1:]) + ".", ""]
        if sub.description:
            lines += [_text(" ".join(sub.description.split())), ""]
        lines += [".. code-block:: text", "", *("   " + ln for ln in _usage(sub)), "", f".. program:: payloadctl {name}", ""]
        for action in options(sub):
            help_text = _help(sub, action)
            body = _text(help_text)
            facts = _facts(action, help_text)
            if facts:
                body += f" ({'; '.join(facts)})" if body else "; ".join(facts)
            lines += [f".. option:: {', '.join(_signature(action))}", "", f"   {body}", ""]
    return lines


class CliReference(SphinxDirective):
    """``.. payloadctl-cli::``: the reference of every sub-command and option."""

    has_content = False

    def run(self):
        from payloadctl.cli import build_parser

        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(reference_rst(build_parser()), "<payloadctl-cli>"), container)
        return container.children


def setup(app):
    """Register ``payloadctl-cli``."""
    app.add_directive("payloadctl-cli", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
