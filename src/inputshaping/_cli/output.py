"""The output rule and the error-free reading of the command line, shared by every verb.

``-o/--out`` follows :mod:`inputshaping._files`; each verb declares what it writes with an
:class:`Output` (file suffixes or a folder, and which arguments are its inputs), checked by
``cli.main`` before any work.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from pathlib import Path


class Output(NamedTuple):
    """What a verb's ``-o/--out`` names: a file of the given suffixes, or a folder.

    ``suffixes`` maps the value of the argument ``by`` (``export --format``) to the suffixes of
    that format, or holds one tuple under ``None`` for every run of the verb. ``inputs`` names
    the arguments holding files the verb reads (an output may not replace them). A named tuple,
    not a dataclass: ``--help`` does not import dataclasses (inspect, ast) for it.
    """

    kind: str
    suffixes: dict[str | None, tuple[str, ...]]
    by: str | None = None
    inputs: tuple[str, ...] = ()

    def allowed(self, args: argparse.Namespace) -> tuple[str, ...]:
        """The suffixes -o may have in this run."""
        return self.suffixes.get(getattr(args, self.by) if self.by else None, ())

    def check(self, args: argparse.Namespace) -> None:
        """Refuse a bad -o before any work is done (the rule of ``inputshaping._files``)."""
        from inputshaping import _files

        if self.kind == "folder":
            _files.output_folder_path(args.out)
            return
        sources = [getattr(args, a) for a in self.inputs if getattr(args, a, None)]
        _files.output_path(args.out, suffixes=self.allowed(args), inputs=sources)


def add_output(p: argparse.ArgumentParser, output: Output, what: str) -> None:
    if output.kind == "folder":
        rule = ("missing folders are created; files of the same names in an existing folder are "
                "replaced; the folder's content appears only when complete")
    else:
        formats = sorted({x for v in output.suffixes.values() for x in v})
        rule = (f"suffix {', '.join(formats)}; missing folders are created, an existing file is "
                "replaced, never an input")
    p.add_argument("-o", "--out", help=f"{what} ({rule})")
    p.set_defaults(output=output)


def add_json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")


def note(args: argparse.Namespace, text: str) -> None:
    """A note for a person ("wrote x"): stdout, or stderr when stdout carries JSON."""
    print(text, file=sys.stderr if getattr(args, "json", False) else sys.stdout)


def written(args: argparse.Namespace, write: Callable[[], Any]) -> None:
    """Call ``write()`` (which writes -o's file or folder) and say what was done."""
    existed = os.path.exists(args.out)
    write()
    note(args, f"{'replaced' if existed else 'wrote'} {args.out}")


def write(args: argparse.Namespace, writer: Callable[[Path], None]) -> None:
    """Write -o's file by the output rule (``writer(tmp)`` writes it all), and say so."""
    from inputshaping._files import write_with

    written(args, lambda: write_with(
        args.out, writer, suffixes=args.output.allowed(args),
        inputs=[getattr(args, a) for a in args.output.inputs if getattr(args, a, None)]))


def write_text(args: argparse.Namespace, text: str) -> None:
    write(args, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def load(path: str) -> Any:
    from inputshaping import schema

    return schema.load(path)


def dumps(value: Any) -> str:
    import json

    from inputshaping import schema

    return json.dumps(schema.jsonable(value), indent=2, allow_nan=False)
