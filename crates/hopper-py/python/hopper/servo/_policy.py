"""The open-loop policy a results file holds, for the servo to play (:func:`load_policy`)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .. import _hopper
from ._log import PathLike


def read_run_spec(spec: PathLike) -> tuple[Path, int | None, str, Any]:
    """The path, the run index (``None`` when ``spec`` gives no ``#RUN``), the text and the parsed
    JSON of a ``PATH[#RUN]`` spec; ValueError naming the path when it is not JSON."""
    path_text, run = _hopper.split_run_spec(os.fspath(spec))
    path = Path(path_text)
    text = path.read_text()
    try:
        return path, run, text, json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON: {e}") from None


def load_policy(spec: PathLike) -> tuple[list[float], dict[str, Any]]:
    """Frequencies (Hz) of the policy in a results file, and the hip settings found with it.

    ``spec`` is a path to a ``hopper.campaign/5`` (or older ``/4``, ``/3``, ``/2``, ``/1``) file
    (its best run, the summary's ``best_run``), ``PATH#RUN`` for the run with index ``RUN``
    (0-based, as ``hopper simulate --policy PATH#RUN`` reads it: in a partial campaign holding
    runs 0 and 4, ``#4`` is the second entry), or a ``hopper.sim/2`` (or older ``/1``) file (its
    ``policy``). The dict holds the hip ``amplitude_deg``, ``offset_deg`` and ``phase_deg`` of the
    robot the policy ran on (a campaign's ``config.robot``, a simulation's ``robot``) where the
    file records them, and ``source`` describing what was picked.
    """
    path, run, text, doc = read_run_spec(spec)
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a JSON object")
    if _hopper.OLDER_SCHEMAS.get(doc.get("schema"), doc.get("schema")) == _hopper.SIM_SCHEMA:
        if run is not None:
            raise ValueError(f"{path}: a {_hopper.SIM_SCHEMA} file has one policy; drop '#{run}'")
        policy, source, robot = doc.get("policy"), f"{path} (simulation)", doc.get("robot")
    else:
        try:
            found = _hopper.policy_info(text, run)
        except ValueError as e:
            raise ValueError(f"{path}: {e}") from None
        if not found["open_loop"]:
            kind = found["kind"]
            raise ValueError(
                f"{path}: a {kind} policy chooses each cycle's frequency from the robot's sensed state, "
                "and the servo has no state sensing: it can only play an open-loop frequency list "
                f"(replay the {kind} policy in simulation with `hopper simulate --policy`)"
            )
        how = "best run" if run is None else "run"
        policy, source = found["omegas"], f"{path} {how} {found['run']} (distance {found['distance']})"
        robot = json.loads(found["robot"].to_json())
    if not isinstance(policy, list) or not policy or not all(isinstance(w, (int, float)) for w in policy):
        raise ValueError(f"{path}: the policy must be a non-empty list of frequencies in Hz")
    hip = robot.get("hip") if isinstance(robot, dict) else None
    hip = hip if isinstance(hip, dict) else {}
    info: dict[str, Any] = {"source": source}
    for key in ("amplitude_deg", "offset_deg", "phase_deg"):
        if isinstance(hip.get(key), (int, float)):
            info[key] = float(hip[key])
    return [float(w) for w in policy], info
