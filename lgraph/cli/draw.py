"""``lgraph draw``: the linear graph as a picture (one ground per domain, the normal tree) or
as Graphviz DOT."""

from __future__ import annotations

import sys
from collections.abc import Callable

from lgraph.cli.common import CLIError, cannot_write, writable, write_text

__all__ = ["add_parser", "cmd_draw"]

_DOT_SUFFIXES = (".dot", ".gv")


def _draw_format(args) -> str:
    """``--format``, or what the suffix of ``--out`` says (``.dot``/``.gv``: DOT)."""
    if args.format:
        return args.format
    if args.out is None:
        raise CLIError("lgraph draw needs --out FILE for a picture (.svg, .png or .pdf), or "
                       "--format dot to print the graph as Graphviz DOT")
    return "dot" if args.out.lower().endswith(_DOT_SUFFIXES) else "picture"


def cmd_draw(args) -> int:
    from lgraph.cli.target import open_target
    from lgraph.display import dot, draw

    writable(args.out, "--out")
    fmt = _draw_format(args)
    if fmt == "dot":
        graph = open_target(args).graph()
        text = dot.graph_dot(graph)
        if args.out is None:
            sys.stdout.write(text)
            return 0
        write_text(args.out, text, "--out")
        print(f"wrote the graph of {graph.name!r} as DOT to {args.out}", file=sys.stderr)
        return 0
    if args.out is None:
        raise CLIError(f"lgraph draw --format {fmt} needs --out FILE (the picture to write)")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise CLIError("lgraph draw needs matplotlib, which is not installed: "
                       "pip install 'lgraph-dynamics[plot]'") from None
    nl = open_target(args)
    try:
        draw.save(nl.graph(), args.out, layout=args.layout,
                  format=None if fmt == "picture" else fmt)
    except OSError as exc:
        raise cannot_write("--out", args.out, exc) from None
    except ValueError as exc:  # a format matplotlib cannot write
        raise CLIError(f"--out {args.out!r}: cannot write: {exc}") from None
    print(f"wrote the graph of {nl.graph().name!r} to {args.out}", file=sys.stderr)
    return 0


def add_parser(sub, file_help: str, add_set: Callable) -> None:
    """Add ``draw`` to the ``lgraph`` parser's ``sub``."""
    d = sub.add_parser("draw", help="draw the linear graph (one ground per domain, normal "
                       "tree bold, links dashed), or write it as Graphviz DOT")
    d.add_argument("file", help=file_help)
    add_set(d)
    d.add_argument("--out", metavar="FILE",
                   help="file to write: a picture (.svg, .png or .pdf; needs matplotlib) or "
                   "DOT (.dot, .gv); with --format dot and no --out, DOT goes to stdout")
    d.add_argument("--format", choices=("png", "svg", "pdf", "dot"),
                   help="what to write (default: from the suffix of --out)")
    d.add_argument("--layout", default="auto",
                   choices=("auto", "dot", "neato", "kamada_kawai", "spring", "planar",
                            "spectral"),
                   help="layout of the nodes: auto (default: Graphviz dot when installed and "
                   "the graph has up to 200 nodes, else kamada_kawai), Graphviz dot or neato, "
                   "or a networkx layout (kamada_kawai up to 200 nodes; planar or spectral "
                   "for larger graphs, up to 1,200 elements)")
    d.set_defaults(func=cmd_draw)
