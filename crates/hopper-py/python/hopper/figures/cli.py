"""Files and the command line: which figures each schema gets, drawing a file, ``main``."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ._common import (
    CAMPAIGNS,
    GENERALIZATIONS,
    RETURN_MAP,
    SERVO_LOG,
    SIM,
    STUDY,
    SWEEP,
    FigureError,
    _doc,
    current,
    load,
)
from .animation import animate
from .curves import learning_curves
from .heights import step_heights
from .held_out import generalization
from .process import learning_process
from .servo_logs import servo_log
from .single_step import return_map
from .sticks import stick_figure
from .sweeps import sweep

SCHEMAS: dict[str, list[tuple[str, Callable[..., Figure]]]] = {
    RETURN_MAP: [("return_map", return_map)],
    SIM: [("stick_figure", stick_figure)],
    **{tag: [("learning_curves", learning_curves), ("learning_process", learning_process)] for tag in CAMPAIGNS},
    STUDY: [("step_heights", step_heights)],
    SWEEP: [("sweep", sweep)],
    SERVO_LOG: [("servo_log", servo_log)],
    **{tag: [("generalization", generalization)] for tag in GENERALIZATIONS},
}
"""The figures drawn for each schema: (name, function of the document)."""


def figures_for(doc: Mapping[str, Any]) -> list[tuple[str, Callable[..., Figure]]]:
    """The (name, function) of every figure for the document's ``"schema"``; FigureError if none."""
    schema = current(doc.get("schema"))
    if schema not in SCHEMAS:
        known = ", ".join(sorted(SCHEMAS))
        raise FigureError(f"unknown schema {schema!r} (known: {known})")
    if schema == SIM and not doc.get("trajectory"):
        raise FigureError("the simulation has no trajectory to draw (simulate with a sample rate)")
    return SCHEMAS[schema]


def draw_file(
    path: Any,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "svg"),
    stem: str | None = None,
    sim_doc: Any = None,
    animation: bool = False,
) -> list[Path]:
    """Draws every figure of a results file into ``out_dir`` as ``{stem}_{figure}.{fmt}``.

    ``path``: the JSON file (or an already loaded document, then give ``stem``). ``sim_doc`` is
    passed to :func:`servo_log`; ``animation`` also writes a GIF of a simulation (and an MP4 if
    ffmpeg is present). Every figure is drawn before any is written, so a bad document leaves no
    partial output. Returns the paths written; raises OSError, ValueError (json.JSONDecodeError,
    FigureError), KeyError or TypeError for a bad file.
    """
    doc = load(path if isinstance(path, Mapping) else Path(path))
    todo = figures_for(doc)
    stem = stem or (Path(path).stem if not isinstance(path, Mapping) else str(doc["schema"]).split("/")[0])
    figs = [(name, fn(doc, sim_doc=sim_doc) if fn is servo_log else fn(doc)) for name, fn in todo]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figs:
        for fmt in formats:
            p = out / f"{stem}_{name}.{fmt}"
            fig.savefig(p, dpi=150)
            written.append(p)
    if animation and doc.get("schema") == SIM:
        written.append(animate(doc, out / f"{stem}_animation.gif"))
        if shutil.which("ffmpeg"):
            written.append(animate(doc, out / f"{stem}_animation.mp4"))
    return written


def _unique_stems(paths: Sequence[str]) -> list[str]:
    stems: list[str] = []
    for p in paths:
        base = Path(p).stem
        stem, k = base, 2
        while stem in stems:
            stem, k = f"{base}-{k}", k + 1
        stems.append(stem)
    return stems


def _error(path: str, message: str) -> int:
    print(f"hopper.figures: error: {path}: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (0, or 2 if any file could not be drawn)."""
    parser = argparse.ArgumentParser(
        prog="python -m hopper.figures",
        description="Draw the paper's figures from hopper's JSON results files (PNG and SVG).",
        epilog="Schemas: " + ", ".join(f"{s} ({', '.join(n for n, _ in f)})" for s, f in SCHEMAS.items()),
    )
    parser.add_argument("files", nargs="+", metavar="FILE", help="hopper JSON results files")
    parser.add_argument("--out", default="figs", metavar="DIR", help="output folder (default: figs/)")
    parser.add_argument(
        "--format", dest="formats", default="png,svg", help="comma-separated formats to write (default: png,svg)"
    )
    parser.add_argument("--sim", metavar="FILE", help="hopper.sim/2 file to overlay on servo logs")
    parser.add_argument(
        "--animate", action="store_true", help="also write a GIF of every simulation (and an MP4 if ffmpeg is present)"
    )
    args = parser.parse_args(argv)
    formats = [f.strip().lstrip(".") for f in args.formats.split(",") if f.strip()]
    sim_doc = None
    if args.sim:
        try:
            sim_doc = _doc(Path(args.sim), SIM)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            return _error(args.sim, str(exc))
    status = 0
    for path, stem in zip(args.files, _unique_stems(args.files)):
        try:
            doc = load(Path(path))
        except json.JSONDecodeError as exc:
            status = _error(path, f"not valid JSON: {exc}")
            continue
        except (OSError, UnicodeDecodeError) as exc:
            status = _error(path, f"cannot read: {getattr(exc, 'strerror', None) or exc}")
            continue
        except (ValueError, TypeError) as exc:
            status = _error(path, str(exc))
            continue
        try:
            for p in draw_file(doc, args.out, formats=formats, stem=stem, sim_doc=sim_doc, animation=args.animate):
                print(p, flush=True)
        except FigureError as exc:
            status = _error(path, str(exc))
        except OSError as exc:
            status = _error(path, f"cannot write its figures to {args.out}: {exc}")
        except KeyError as exc:
            status = _error(path, f"missing field {exc} for a {doc.get('schema')} document")
        except (ValueError, TypeError, IndexError, AttributeError) as exc:
            status = _error(path, f"cannot draw this {doc.get('schema')!s} document: {exc}")
    return status
