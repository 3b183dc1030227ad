"""Learning on the real robot: the §IV.A learner of ``hopper optimize`` with the servo in the loop.

One episode at a time, :func:`learn` draws a policy from Q (eq. 6, the core's
:class:`hopper.Learner` and :class:`hopper.Rng`, exactly as a campaign run draws it), waits until
the robot is ready, plays it on the hip servo (:meth:`hopper.servo.Servo.play`, with its safety
limits; torque goes off at its end), asks for the outcome (leg steps completed, distance in m),
and updates Q (eq. 7–8). The outcome comes from a callable: the operator typing a line, a
command (a camera tracker, a foot switch), or :func:`simulated_outcome` standing in a simulated
robot for the real one.

The journal (``hopper.robot-learn/3``, JSON lines) makes the session crash-safe: a header with
everything that determines the session, then one line per episode (the actions, the outcome,
the random stream's position and Q after the update), each flushed and fsync'd before the next
episode starts. Every line carries a ``digest``: the SHA-256 of each of its other fields.
:func:`read_journal` checks it line by line: a torn last line (a crash or power cut during the
write) is reported and dropped; anything else wrong is an error naming the line and the field:
a field whose digest does not match was edited; the draws are replayed from the header's seed
and stream (each line's actions and ``word_pos`` must be what they give) and Q from the header's
through every recorded outcome (each line's Q must match), so an edited journal is refused even
with its digests recomputed. Resuming from it gives, for the same outcomes, the same final Q
byte for byte as an uninterrupted session.

A session holds an exclusive lock on its journal (:func:`lock_journal`: ``flock`` on the file
itself, so nothing is left beside it) while it runs: a second session on the same journal is
refused, naming the process that holds it. The kernel drops the lock when the holder ends, even
by ``kill -9``, and the journal can then be resumed.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import math
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from .. import Learner, Rng, Robot, __version__, _hopper, run_episode
from ._policy import read_run_spec

PathLike = Union[str, "os.PathLike[str]"]

#: ``schema`` of a journal's header line.
JOURNAL_SCHEMA = "hopper.robot-learn/3"
#: The journals written before the leg cycles were named so (each line's ``steps``, the header
#: learner's ``max_steps``): read, checked and continued in their own keys.
JOURNAL_SCHEMA_2 = "hopper.robot-learn/2"
#: The schema of journals written before lines carried digests: refused for resume.
_UNDIGESTED_SCHEMAS = ("hopper.robot-learn/1",)


class Quit(Exception):
    """The operator asked to end the session (``q``, or the end of the input)."""


@dataclass(frozen=True)
class EpisodeOutcome:
    """What the robot did in one episode: leg ``cycles`` completed, the ``distance`` travelled
    (m), and whether it fell (``failed``: in cycle ``cycles + 1``)."""

    cycles: int
    distance: float
    failed: bool

    @property
    def steps(self) -> int:
        """``cycles`` by its old name."""
        return self.cycles


def _cycles_key(schema: Any) -> str:
    """The key of a journal line's leg cycles in a journal of ``schema``: ``steps`` in /2."""
    return "steps" if schema == JOURNAL_SCHEMA_2 else "cycles"


def parse_outcome(text: str, max_steps: int) -> EpisodeOutcome:
    """An operator's outcome line: ``STEPS [DISTANCE_M]`` (``7``: 7 leg steps, then a fall;
    ``7 1.23``: and 1.23 m travelled; ``50 4.1`` with ``max_steps`` = 50: every step done).
    A missing distance counts as 0 m. Raises ``ValueError`` naming what is wrong."""
    parts = text.split()
    if not 1 <= len(parts) <= 2:
        raise ValueError(f"{text.strip()!r}: expected STEPS [DISTANCE_M], e.g. '7 1.23'")
    if not re.fullmatch(r"\d+", parts[0]):
        raise ValueError(f"steps = {parts[0]!r}: expected a whole number of leg steps")
    distance = 0.0
    if len(parts) == 2:
        try:
            distance = float(parts[1])
        except ValueError:
            raise ValueError(f"distance = {parts[1]!r}: expected a number of metres") from None
    return outcome_of(int(parts[0]), distance, max_steps)


def outcome_of(steps: Any, distance: Any, max_steps: int) -> EpisodeOutcome:
    """Checks an outcome: ``steps`` an int in ``0..=max_steps``, ``distance`` a finite number
    within ±100 m. ``steps == max_steps`` means the whole policy was done."""
    if isinstance(steps, bool) or not isinstance(steps, int):
        raise ValueError(f"steps = {steps!r}: expected a whole number of leg steps")
    if not 0 <= steps <= max_steps:
        raise ValueError(f"steps = {steps}: must be in 0..={max_steps} (the policy's length)")
    if isinstance(distance, bool) or not isinstance(distance, (int, float)):
        raise ValueError(f"distance = {distance!r}: expected a number of metres")
    if isinstance(distance, int) and abs(distance) > 100:
        shown = str(distance) if len(str(distance)) <= 20 else f"{str(distance)[:12]}... ({len(str(distance))} digits)"
        raise ValueError(f"distance = {shown}: must be a finite number within ±100 m")
    distance = float(distance)
    if not (math.isfinite(distance) and abs(distance) <= 100.0):
        raise ValueError(f"distance = {distance}: must be a finite number within ±100 m")
    return EpisodeOutcome(steps, distance, steps < max_steps)


def simulated_outcome(robot: Robot, y0: float = 0.03, xdot0: float = 0.0) -> Callable[..., EpisodeOutcome]:
    """An outcome source that stands a simulated ``robot`` in for the real one: each policy is
    run by :func:`hopper.run_episode` from an apex ``y0`` m up, moving at ``xdot0`` m/s. The
    start is checked now, as a campaign's is (``ValueError`` naming ``y0`` or ``xdot0``)."""
    _hopper.campaign_config(robot=robot, runs=1, episodes=1, y0=y0, xdot0=xdot0)

    def outcome(episode: int, policy_hz: Sequence[float]) -> EpisodeOutcome:
        steps, failed, distance = run_episode(list(policy_hz), robot=robot, y0=y0, xdot0=xdot0)
        return EpisodeOutcome(int(steps), float(distance), bool(failed))

    return outcome


# ---------------------------------------------------------------------------------------------
# The journal


@dataclass
class Journal:
    """A journal's contents: the ``header`` (dict), the recorded ``episodes`` (dicts) in order,
    the ``learner`` with every one of them learnt and ``rng``, the random stream right after
    their draws; ``dropped`` says why a torn last line was dropped (None if none was);
    ``good_bytes``: the length of the file without it."""

    path: Path
    header: dict[str, Any]
    learner: Learner
    rng: Rng
    episodes: list[dict[str, Any]] = field(default_factory=list)
    dropped: str | None = None
    good_bytes: int = 0


def _q_rows(learner: Learner) -> list[list[float]]:
    return [[float(v) for v in row] for row in learner.q]


def _line(doc: Mapping[str, Any]) -> bytes:
    """A journal line: ``doc`` with its ``digest`` added, compact JSON, newline-terminated."""
    signed = {**doc, "digest": _digests(doc)}
    return (json.dumps(signed, separators=(",", ":"), allow_nan=False) + "\n").encode()


def _digest(value: Any) -> str:
    """SHA-256 (lowercase hex) of ``value`` as canonical JSON (sorted keys, compact)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _digests(doc: Mapping[str, Any]) -> dict[str, str]:
    """The ``digest`` of a journal line: each field's :func:`_digest`, by name."""
    return {key: _digest(value) for key, value in doc.items() if key != "digest"}


def _check_digests(doc: Mapping[str, Any], where: str) -> None:
    """Refuses a line whose fields do not match its ``digest``, naming the first that differs."""
    digest = doc.get("digest")
    if not isinstance(digest, dict):
        raise ValueError(f"{where}: has no digest: the journal was edited or written by another program")
    fields = [k for k in doc if k != "digest"]
    for key in fields:
        if key not in digest:
            raise ValueError(f"{where}: {key} is not covered by the line's digest: it was added by hand")
        if _digest(doc[key]) != digest[key]:
            shown = json.dumps(doc[key], allow_nan=False)
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise ValueError(f"{where}: {key} = {shown} does not match the line's digest: it was edited")
    for key in digest:
        if key not in doc:
            raise ValueError(f"{where}: {key} is missing: the line's digest names it (the line was edited)")


def read_journal(path: PathLike) -> Journal:
    """Reads and checks a journal (see the module docs). ``ValueError`` names the line at fault;
    a torn last line is dropped and reported in :attr:`Journal.dropped`."""
    path = Path(path)
    data = path.read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()  # the bytes after the last newline: empty unless the last line is torn
    dropped = None
    if tail:
        dropped = f"{path}: the last line ({len(tail)} bytes, no newline) was cut off mid-write; it is dropped"
    good = len(data) - len(tail)
    docs = []
    for i, raw in enumerate(lines, start=1):
        try:
            doc = json.loads(raw)
            if not isinstance(doc, dict):
                raise ValueError("not a JSON object")
        except ValueError as e:
            raise ValueError(f"{path}: line {i} is corrupted ({e}); the journal cannot be trusted") from None
        docs.append(doc)
    if not docs:
        raise ValueError(f"{path}: no header line (an empty or torn journal: start a new session)")
    header = docs[0]
    if header.get("schema") in _UNDIGESTED_SCHEMAS:
        raise ValueError(f"{path}: line 1: schema = {header['schema']!r}: a journal of an older hopper, without "
                         "digests, cannot be trusted to resume from; start a new session")
    if header.get("schema") not in (JOURNAL_SCHEMA, JOURNAL_SCHEMA_2):
        raise ValueError(f"{path}: line 1: schema = {header.get('schema')!r}: expected {JOURNAL_SCHEMA!r} "
                         f"(or {JOURNAL_SCHEMA_2!r})")
    _check_digests(header, f"{path}: line 1")
    for key in ("learner", "q0", "seed", "stream"):
        if key not in header:
            raise ValueError(f"{path}: line 1: the header has no {key!r}")
    learner, _ = _session_learner(header, path)
    rng = _session_rng(header, path)
    header = {k: v for k, v in header.items() if k != "digest"}
    journal = Journal(path, header, learner, rng, [], dropped, good)
    for n, doc in enumerate(docs[1:]):
        where = f"{path}: line {n + 2}"
        _check_digests(doc, where)
        doc = {k: v for k, v in doc.items() if k != "digest"}
        _check_episode(doc, n, learner, rng, where, _cycles_key(header["schema"]))
        journal.episodes.append(doc)
    return journal


def _session_rng(header: Mapping[str, Any], where: Any) -> Rng:
    """The random stream the header names: ``Rng(seed, stream)``."""
    for key in ("seed", "stream"):
        value = header[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"{where}: line 1: {key} = {value!r}: expected a whole number ≥ 0")
    try:
        return Rng(header["seed"], header["stream"])
    except (TypeError, ValueError, OverflowError) as e:
        raise ValueError(f"{where}: line 1: seed or stream: {e}") from None


def _session_learner(header: Mapping[str, Any], where: Any) -> tuple[Learner, dict[str, Any]]:
    try:
        config = dict(header["learner"])
        return Learner(**config, q=header["q0"]), config
    except (TypeError, ValueError, IndexError) as e:
        raise ValueError(f"{where}: line 1: learner or q0: {e}") from None


def _check_episode(doc: Mapping[str, Any], n: int, learner: Learner, rng: Rng, where: str, cycles: str) -> None:
    """Replays episode ``n``: its draws from ``rng`` (the line's actions, policy and
    ``word_pos`` must be what they give) and its update of ``learner`` (the line's Q must be
    what its outcome gives); ``cycles`` is the key of the line's leg cycles."""
    missing = [k for k in ("episode", "actions", "policy_hz", cycles, "distance", "failed", "word_pos", "q")
               if k not in doc]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}")
    if doc["episode"] != n:
        raise ValueError(f"{where}: episode = {doc['episode']!r}, expected {n} (lines out of order)")
    actions = [int(a) for a in learner.propose(rng)]
    if doc["actions"] != actions:
        raise ValueError(f"{where}: actions are not what the header's seed and stream draw at episode {n}: "
                         "the journal was edited")
    pos = doc["word_pos"]
    if isinstance(pos, bool) or not isinstance(pos, int) or pos != rng.word_pos:
        raise ValueError(f"{where}: word_pos = {pos!r}: the random stream is at {rng.word_pos} after episode {n}'s "
                         "draws: the journal was edited")
    try:
        out = outcome_of(doc[cycles], doc["distance"], learner.max_cycles)
        if out.failed != doc["failed"]:
            raise ValueError(f"failed = {doc['failed']!r} contradicts {cycles} = {doc[cycles]}")
        learner.update(doc["actions"], out.cycles, out.failed, out.distance)
    except (TypeError, ValueError, IndexError) as e:
        raise ValueError(f"{where}: {e}") from None
    played = [float(w) for w in learner.omegas(actions)][: out.cycles + int(out.failed)]
    if doc["policy_hz"] != played:
        raise ValueError(f"{where}: policy_hz is not what its actions command: the journal was edited")
    if _q_rows(learner) != doc["q"]:
        raise ValueError(f"{where}: its Q is not what its outcome gives: the journal was edited or damaged")


class JournalLock:
    """An exclusive lock on a journal, held by this process until :meth:`close` (a context
    manager): made by :func:`lock_journal`; give it to :func:`learn` as ``journal``."""

    def __init__(self, path: Path, fd: int, created: bool) -> None:
        self.path = path
        self.fd = fd
        self.created = created

    def __enter__(self) -> "JournalLock":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self.fd < 0

    def close(self) -> None:
        """Releases the lock; a journal this lock created and nothing was written to (the session
        failed before its header) is removed, so that the same command can be given again."""
        if self.fd < 0:
            return
        try:
            if self.created and os.fstat(self.fd).st_size == 0:
                os.unlink(self.path)
        finally:
            os.close(self.fd)
            self.fd = -1


def lock_journal(path: PathLike, *, create: bool = False) -> JournalLock:
    """Locks the journal at ``path`` for this process (``flock``, exclusive, not waiting):
    ``create=True`` makes a new empty journal (an existing file is refused), else the file must
    exist. ``OSError`` if another process holds it, naming that process."""
    path = Path(path)
    if create:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            raise OSError(f"{path}: exists; continue it with --resume, or choose another journal") from None
    else:
        try:
            fd = os.open(path, os.O_RDWR)
        except OSError as e:
            raise OSError(f"{path}: cannot open the journal: {e.strerror or e}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        holder = _lock_holder(fd)
        os.close(fd)
        if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise OSError(f"{path}: cannot lock the journal: {e.strerror or e}") from None
        raise OSError(f"{path}: in use by another learning session ({holder}); wait for it to end, or stop "
                      "it, then --resume") from None
    return JournalLock(path, fd, create)


def _lock_holder(fd: int) -> str:
    """Who holds the flock on the file open as ``fd``: ``process N (COMMAND)`` from Linux's
    /proc/locks, else "another process"."""
    try:
        inode = os.fstat(fd).st_ino
        with open("/proc/locks") as f:
            for line in f:
                parts = line.split()
                if len(parts) >= 6 and parts[1] == "FLOCK" and parts[5].rsplit(":", 1)[-1] == str(inode):
                    pid = parts[4]
                    try:
                        with open(f"/proc/{pid}/cmdline", "rb") as c:
                            command = c.read().replace(b"\0", b" ").decode(errors="replace").strip()
                    except OSError:
                        command = ""
                    return f"process {pid}" + (f": {command[:120]}" if command else "")
    except OSError:
        pass
    return "another process"


def _append(fd: int, doc: Mapping[str, Any]) -> None:
    """Appends one line and waits until it is on the disk."""
    data = _line(doc)
    written = 0
    while written < len(data):
        written += os.write(fd, data[written:])
    os.fsync(fd)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# ---------------------------------------------------------------------------------------------
# The loop


@dataclass
class LearnResult:
    """A finished (or ended) session: the ``learner`` (its Q after the last episode), the
    ``episodes`` run in this call and in the journal before it (dicts as in the journal),
    and whether the operator ended it early (``quit``)."""

    learner: Learner
    episodes: list[dict[str, Any]]
    quit: bool = False

    @property
    def q(self) -> list[list[float]]:
        """Q after the last episode, one row per leg step."""
        return _q_rows(self.learner)


def new_header(
    learner: Learner,
    *,
    seed: int = 0,
    stream: int = 0,
    init: str | None = None,
    hip: Mapping[str, float] | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The journal header of a session starting from ``learner`` (its configuration and Q) with
    the random stream ``Rng(seed, stream)``; ``init`` names the campaign it was warm-started
    from, ``hip`` holds A, B, φ0 in degrees, ``extra`` anything else worth keeping."""
    return {
        "schema": JOURNAL_SCHEMA,
        "hopper_version": __version__,
        "learner": learner.config,
        "q0": _q_rows(learner),
        "seed": int(seed),
        "stream": int(stream),
        "init": init,
        "hip": dict(hip or {}),
        **dict(extra or {}),
    }


def learn(
    episodes: int,
    outcome: Callable[[int, list[float]], EpisodeOutcome],
    *,
    servo: Any = None,
    learner: Learner | None = None,
    seed: int = 0,
    stream: int = 0,
    hip: Mapping[str, float] | None = None,
    rate_hz: float = 200.0,
    journal: PathLike | JournalLock | None = None,
    resume: bool = False,
    header_extra: Mapping[str, Any] | None = None,
    ready: Callable[[int, list[float]], None] | None = None,
    play_cycles: Callable[[EpisodeOutcome], int] | None = None,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> LearnResult:
    """Runs learning episodes on the robot until ``episodes`` have been recorded in all.

    - ``outcome(episode, policy_hz)`` returns the :class:`EpisodeOutcome` of the policy just
      played (raise :class:`Quit` to end the session; the episode is then not recorded).
    - ``servo``: an open :class:`hopper.servo.Servo` that plays each policy with ``hip``
      (``amplitude_deg``, ``offset_deg``, ``phase_deg``) at ``rate_hz``; None plays nothing.
      Torque goes off at the end of every play and again when the session ends, however.
    - ``ready(episode, policy_hz)`` is called before each play (the operator places the robot
      and presses Enter; raise :class:`Quit` to end). ``play_cycles(outcome)``: when given, the
      outcome is asked first and only that many cycles are played (a simulated robot, which
      tells beforehand where it falls).
    - ``learner``: the starting learner (None: the defaults, cold start at q_init); draws come
      from ``Rng(seed, stream)``.
    - ``journal``: a path; a new journal is created (an existing file is refused unless
      ``resume``), or with ``resume=True`` an existing one is continued: its header replaces
      ``learner``, ``seed``, ``stream`` and ``hip``, and its episodes are not run again. The
      journal is locked for the session (:func:`hopper.servo.learning.lock_journal`); a
      :class:`hopper.servo.learning.JournalLock` the caller already holds may be given instead
      of the path (it stays the caller's to close).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not 1 <= episodes <= 1_000_000:
        raise ValueError(f"episodes = {episodes!r}: must be an int in 1..=1000000")
    done: list[dict[str, Any]] = []
    lock: JournalLock | None = None
    owned = not isinstance(journal, JournalLock)
    if resume and journal is None:
        raise ValueError("resume: give the journal to resume")
    if journal is not None:
        lock = lock_journal(journal, create=not resume) if owned else journal  # type: ignore[arg-type]
    try:
        if resume:
            assert lock is not None
            j = read_journal(lock.path)
            if j.dropped:
                print(j.dropped, file=sys.stderr, flush=True)
            learner, rng = j.learner, j.rng
            done = list(j.episodes)
            seed, stream = int(j.header["seed"]), int(j.header["stream"])
            hip = j.header.get("hip") or hip
            os.ftruncate(lock.fd, j.good_bytes)  # drops a torn last line for good
            os.lseek(lock.fd, 0, os.SEEK_END)
            os.fsync(lock.fd)
        else:
            learner = learner.copy() if learner is not None else Learner()
            rng = Rng(seed, stream)
            if lock is not None:
                _append(lock.fd, new_header(learner, seed=seed, stream=stream, hip=hip, extra=header_extra))
                _fsync_dir(lock.path)
    except BaseException:
        if lock is not None and owned:
            lock.close()
        raise
    fd = None if lock is None else lock.fd
    # A resumed /2 journal goes on in its own keys.
    cycles_key = _cycles_key(j.header["schema"]) if resume else "cycles"
    hip = dict(hip or {})
    quit_early = False
    try:
        for episode in range(len(done), episodes):
            actions = [int(a) for a in learner.propose(rng)]
            policy = [float(w) for w in learner.omegas(actions)]
            try:
                if ready is not None:
                    ready(episode, policy)
                result: EpisodeOutcome | None = None
                cycles = len(policy)
                if play_cycles is not None:
                    result = outcome(episode, policy)
                    cycles = max(1, min(len(policy), play_cycles(result)))
                if servo is not None:
                    servo.play(policy[:cycles], rate_hz=rate_hz, **hip)
                if result is None:
                    result = outcome(episode, policy)
            except Quit:
                quit_early = True
                break
            learner.update(actions, result.cycles, result.failed, result.distance)
            doc = {
                "episode": episode,
                "actions": actions,
                "policy_hz": policy[: min(len(policy), result.cycles + int(result.failed))],
                cycles_key: result.cycles,
                "distance": result.distance,
                "failed": result.failed,
                "word_pos": rng.word_pos,
                "q": _q_rows(learner),
            }
            if fd is not None:
                _append(fd, doc)
            done.append(doc)
            if on_episode is not None:
                on_episode(doc)
    finally:
        try:
            if servo is not None and not servo.closed:
                servo.release()
        finally:
            if lock is not None and owned:
                lock.close()
    return LearnResult(learner, done, quit_early)


# ---------------------------------------------------------------------------------------------
# Warm start


def warm_start(spec: PathLike) -> tuple[Learner, dict[str, Any]]:
    """The learner of a simulated campaign, to continue on the robot: ``results.json`` (the run
    with the best episode) or ``results.json#RUN`` (the run whose index is RUN). Returns the
    learner (the campaign's learner settings and that run's final Q) and a dict with the
    campaign's ``robot`` (dict), ``start`` (``y0``, ``xdot0``), ``hip`` (A, B, φ0 in degrees)
    and ``source`` (what was picked)."""
    path, run, text, doc = read_run_spec(spec)
    if not isinstance(doc, dict) or doc.get("schema") not in _hopper.CAMPAIGN_SCHEMAS:
        raise ValueError(f"{path}: expected a {_hopper.CAMPAIGN_SCHEMA} file (the output of hopper optimize)")
    # The check every reader of a campaign makes: the digests of its config and runs.
    try:
        _hopper.Campaign.from_json(text)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    config = doc.get("config") or {}
    runs = [r for r in doc.get("runs") or [] if isinstance(r, dict)]
    if not runs:
        raise ValueError(f"{path}: the campaign has no finished runs")
    how = "best run" if run is None else "run"
    try:
        best = (doc.get("summary") or {}).get("best_run")
        chosen = runs[_hopper.select_run([r.get("seed") for r in runs], best, run)]
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: {e}") from None
    run = chosen["seed"]
    try:
        learner = Learner(**config["learner"], q=chosen["q"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: run {run}: its learner or Q cannot be used: {e}") from None
    robot = config.get("robot") or {}
    hip_keys = ("amplitude_deg", "offset_deg", "phase_deg")
    hip = {k: float(v) for k, v in (robot.get("hip") or {}).items() if k in hip_keys}
    start = config.get("start") or {}
    info = {
        "robot": robot,
        "start": {"y0": float(start.get("y0", 0.03)), "xdot0": float(start.get("xdot0", 0.0))},
        "hip": hip,
        "source": f"{path} {how} {run}",
        "spec": f"{path}#{run}",
    }
    return learner, info


def robot_toml(robot: Mapping[str, Any]) -> str:
    """A robot dict (sections of keys, as :meth:`hopper.Robot.to_dict` gives) as ``robot.toml``
    text; None values are left out."""
    lines = []
    top = [(k, v) for k, v in robot.items() if not isinstance(v, Mapping)]
    for key, value in top:
        if value is not None:
            lines.append(f"{key} = {_toml_value(value)}")
    for section, table in robot.items():
        if isinstance(table, Mapping):
            lines.append(f"\n[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None]
    return "\n".join(lines).lstrip("\n") + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    return json.dumps(str(v))
