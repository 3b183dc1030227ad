"""Figures of Iida & Tedrake's paper drawn from hopper's JSON results files.

Every function takes a parsed document (a ``dict``), a path to a JSON file, or an object with
``to_json()`` such as :class:`hopper.SimResult`; it returns the :class:`matplotlib.figure.Figure`
it drew on. ``ax`` draws into existing axes instead of a new figure (a pair of axes for the
two-panel figures); ``out`` saves the figure: a path with a suffix (``.png``, ``.svg``, ``.pdf``)
is written as it is, a path without one gets both ``.png`` and ``.svg``.

Figures never touch pyplot or a display: they are built on :class:`~matplotlib.figure.Figure`
with the Agg canvas, so this module works headless and leaves the user's pyplot backend alone.

==========================  =======================  ======================================
function                    document                 paper
==========================  =======================  ======================================
:func:`return_map`          ``hopper.return-map/2``  Fig. 3: y1 and ω against y0, by gait
:func:`stick_figure`        ``hopper.sim/2``         Fig. 4: stick figures over the terrain
:func:`learning_curves`     ``hopper.campaign/5``    Fig. 5: distance and leg steps per episode
:func:`learning_process`    ``hopper.campaign/5``    Fig. 6: ω of every leg step and episode
:func:`step_heights`        ``hopper.study/4``       Fig. 8: distance and steps against height
:func:`sweep`               ``hopper.sweep/2``       speed and cycles against a fixed ω
:func:`servo_log`           ``hopper.servo-log/1``   servo target and measured angle
:func:`animate`             ``hopper.sim/2``         GIF (or MP4) of a run
==========================  =======================  ======================================

:func:`generalization` draws a ``hopper.generalization/3`` file of
``hopper study generalization`` in the manner of Fig. 8, one line per method.

Units: lengths m, times s, speeds m/s, frequencies Hz; angles are stored in rad and plotted in
degrees. Episodes are plotted 1-based (episode 1 is the first), leg steps N = 1, 2, ….

Command line: ``python -m hopper.figures FILE [FILE ...] --out figs/`` writes PNG and SVG of every
figure each file's ``"schema"`` allows and prints the paths; a bad file exits with status 2.

Besides numpy and matplotlib it uses two things of :mod:`hopper` so that each lives in one
place: the servo log's layout (:class:`hopper.servo.ServoLog`) and the rule that picks a run of a
campaign (``FILE#RUN`` and ``run=`` mean the run index, as in ``hopper simulate --policy``).

One module per figure (``single_step``, ``sticks``, ``curves``, ``process``, ``heights``,
``held_out``, ``sweeps``, ``servo_logs``, ``animation``), the document and axes helpers they
share in ``_common`` and the command line in ``cli``; every name is importable from here.
"""

from __future__ import annotations

from ._common import FigureError, load, save
from .animation import animate
from .cli import SCHEMAS, draw_file, figures_for, main
from .curves import learning_curves
from .heights import step_heights
from .held_out import generalization
from .process import learning_process
from .servo_logs import servo_log
from .single_step import return_map
from .sticks import simulate_doc, stick_figure, stick_points
from .sweeps import sweep

__all__ = [
    "SCHEMAS",
    "FigureError",
    "animate",
    "draw_file",
    "figures_for",
    "generalization",
    "learning_curves",
    "learning_process",
    "load",
    "main",
    "return_map",
    "save",
    "servo_log",
    "simulate_doc",
    "step_heights",
    "stick_figure",
    "stick_points",
    "sweep",
]

