"""Command line of :mod:`hopper.servo`.

    python -m hopper.servo play results.json --protocol dynamixel --port /dev/ttyUSB0
    python -m hopper.servo play results.json#3 --protocol maestro --dry-run stream.txt
    python -m hopper.servo read --protocol dynamixel --port /dev/ttyUSB0     # for calibration
    python -m hopper.servo release --protocol dynamixel --port /dev/ttyUSB0  # torque off
    python -m hopper.servo learn --init results.json --journal run.jsonl --config servo.json
    python -m hopper.servo learn --resume run.jsonl --config servo.json
    python -m hopper.servo identify hip-log.json --out servo-fit.toml

``--config FILE`` reads a JSON object of :func:`hopper.servo.open` keyword arguments (protocol,
port, baudrate, servo_id, channel, calibration, limits, timeouts); flags given on the command
line override it. Exit status: 0 done, 1 servo or port fault, 2 bad arguments or input, 130
interrupted by Ctrl-C, 128 + N ended by signal N (SIGTERM 143, SIGHUP 129, SIGQUIT 131, SIGUSR1
138, SIGALRM 142, Ctrl-Z 148: every catchable signal that would end or stop the process). The
servo is made safe (torque off, or the neutral pulse) in every case.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .. import Learner, Robot, _hopper
from .._args import finite as _finite
from .._args import int_in as _int_in
from . import DEFAULT_BAUDRATE, MAX_BAUDRATE, PROTOCOLS, ServoError, ServoLog, load_policy
from . import open as open_servo
from .identification import OVERLAY_HEADER, identify
from .learning import (
    EpisodeOutcome,
    JournalLock,
    Quit,
    learn,
    lock_journal,
    outcome_of,
    parse_outcome,
    read_journal,
    simulated_outcome,
    warm_start,
)


class Terminated(BaseException):
    """A signal that would end or stop the process arrived (SIGTERM, SIGHUP, SIGQUIT, ...: see
    :data:`ENDING_SIGNALS`): raised from the signal handler so that whatever runs (the streaming
    loop included, which checks for signals between samples) unwinds and the servo is made safe
    on the way out."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: Every catchable signal whose default action ends the process (or stops it, leaving the servo
#: powered: Ctrl-Z, a background read or write of the terminal). Each ends the command with the
#: servo made safe, exit 128 + N. SIGINT is Python's KeyboardInterrupt (exit 130); SIGPIPE is
#: ignored by Python (a write raises instead); SIGSEGV, SIGBUS, SIGFPE, SIGILL and SIGTRAP are
#: faults of the process itself, not requests to stop. SIGKILL and SIGSTOP cannot be caught.
ENDING_SIGNALS = tuple(
    getattr(signal, name)
    for name in ("SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGVTALRM", "SIGPROF",
                 "SIGXCPU", "SIGXFSZ", "SIGPOLL", "SIGPWR", "SIGSTKFLT", "SIGSYS", "SIGTSTP", "SIGTTIN", "SIGTTOU")
    if hasattr(signal, name)
)


def _terminate(signum: int, _frame: Any) -> None:
    _stop_listening()
    raise Terminated(signum)


def _interrupt(_signum: int, _frame: Any) -> None:
    _stop_listening()
    raise KeyboardInterrupt


def _stop_listening() -> None:
    """The first signal ends the run; the ones after it, while the servo is being made safe and
    the exit reported, change nothing: raising again would cut the release short. (A handler
    that does nothing, not SIG_IGN: a signal already pending would be reported as a race.)"""
    for sig in (signal.SIGINT, *ENDING_SIGNALS):
        signal.signal(sig, _ignore)


def _ignore(_signum: int, _frame: Any) -> None:
    """A signal after the first: the servo is already being made safe."""


_OPEN_KEYS = (
    "protocol", "port", "dry_run", "baudrate", "servo_id", "channel", "calibration", "min_angle_deg",
    "max_angle_deg", "max_rate_deg_s", "timeout_s", "retries", "read_back", "status_return",
)


def _add_connection(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("servo")
    g.add_argument("--config", type=Path, help="JSON object of hopper.servo.open() keyword arguments")
    g.add_argument("--protocol", choices=PROTOCOLS)
    where = g.add_mutually_exclusive_group()
    where.add_argument("--port", help="serial device, e.g. /dev/ttyUSB0")
    where.add_argument("--dry-run", type=Path, help="write the byte stream and timing to this file instead")
    g.add_argument("--baudrate", type=_int_in("--baudrate", 1, MAX_BAUDRATE),
                   help=f"bit/s (default: {', '.join(f'{n} {b}' for n, b in DEFAULT_BAUDRATE.items())})")
    g.add_argument("--id", dest="servo_id", type=_int_in("--id", 0, 252), help="Dynamixel id (default 1)")
    g.add_argument("--channel", type=_int_in("--channel", 0, 23), help="Maestro channel (default 0)")
    g.add_argument("--calibration", type=Path, help="JSON file of the protocol's calibration fields")
    g.add_argument("--min-angle-deg", type=_finite("--min-angle-deg"), help="lowest θ1 ever commanded (default 0)")
    g.add_argument("--max-angle-deg", type=_finite("--max-angle-deg"), help="highest θ1 ever commanded (default 80)")
    g.add_argument("--max-rate-deg-s", type=_finite("--max-rate-deg-s", True),
                   help="largest commanded rate, deg/s (default 900)")
    g.add_argument("--timeout-s", type=_finite("--timeout-s", True),
                   help="longest wait for one reply, s (default 0.05)")
    g.add_argument("--retries", type=_int_in("--retries", 0, 100),
                   help="repeats after a late or damaged reply (default 2)")
    rb = g.add_mutually_exclusive_group()
    rb.add_argument("--read-back", dest="read_back", action="store_true", default=None)
    rb.add_argument("--no-read-back", dest="read_back", action="store_false")
    g.add_argument("--status-return", choices=("all", "read"), help="Dynamixel Status Return Level 2 or 1")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m hopper.servo", description="Drive the hopper's hip servo.")
    sub = parser.add_subparsers(dest="command", required=True)
    play = sub.add_parser("play", help="stream a policy's hip target to the servo")
    play.add_argument("results", help="hopper.campaign file (best run), FILE#RUN, or a hopper.sim/2 file")
    _add_hip(play, "the file's")
    play.add_argument("--cycles", type=_int_in("--cycles", 1, 1_000_000), help="play only the first N motor cycles")
    play.add_argument("--out", type=Path, help="save the log (hopper.servo-log/1 JSON) here")
    _add_connection(play)
    read = sub.add_parser("read", help="print the present position (torque stays as it is)")
    read.add_argument("--count", type=int, default=1, help="readings, 0.2 s apart (default 1)")
    _add_connection(read)
    release = sub.add_parser("release", help="make the servo safe: torque off / neutral pulse")
    _add_connection(release)

    lrn = sub.add_parser("learn", help="learn on the robot: the learner of hopper optimize with the servo in the loop")
    where = lrn.add_mutually_exclusive_group(required=True)
    where.add_argument("--journal", type=Path, help="new journal (JSON lines, fsync'd after every episode)")
    where.add_argument("--resume", type=Path, help="continue this journal (its settings are used)")
    lrn.add_argument("--episodes", type=_int_in("--episodes", 1, 1_000_000), default=100,
                     help="episodes in the whole session, resumed ones included (default 100)")
    start = lrn.add_mutually_exclusive_group()
    start.add_argument("--init", help="warm start: results.json (best run) or results.json#RUN of hopper optimize")
    start.add_argument("--learner", type=Path, help="cold start with these learner settings (learn.toml)")
    lrn.add_argument("--seed", type=_int_in("--seed", 0, 2**63 - 1), default=0, help="seed of the draws (default 0)")
    lrn.add_argument("--outcome-cmd", help="command printing {\"cycles\": N, \"distance\": M} after each episode "
                     "(HOPPER_EPISODE, HOPPER_POLICY in its environment); default: the operator types it")
    lrn.add_argument("--outcome-timeout-s", type=_finite("--outcome-timeout-s", True), default=600.0,
                     help="longest wait for the outcome command, s (default 600)")
    lrn.add_argument("--simulate-robot", metavar="PRESET|TOML",
                     help="a simulated robot gives the outcomes (the player runs against --dry-run)")
    lrn.add_argument("--no-playback", action="store_true", help="with --simulate-robot: do not stream at all")
    lrn.add_argument("--y0", type=_finite("--y0", True), help="with --simulate-robot: start apex clearance, m "
                     "(default: the campaign's, else 0.03)")
    _add_hip(lrn, "the campaign's")
    _add_connection(lrn)

    ident = sub.add_parser("identify", help="fit the hip's Kp, Kd and delay to a log of the leg lifted off the ground")
    ident.add_argument("log", type=Path, help="hopper.servo-log/1 file (python -m hopper.servo play --out)")
    ident.add_argument("--out", type=Path, required=True, help="robot TOML overlay to write ([hip] kp, kd, delay_s)")
    ident.add_argument("--force", action="store_true",
                       help="replace --out even when it holds something other than an overlay identify wrote")
    ident.add_argument("--robot", type=Path,
                       help="robot.toml with the leg's masses and lengths (default: the default preset)")
    ident.add_argument("--preset", help="a named robot preset instead (paper, calibrated)")
    return parser


def _add_hip(p: argparse.ArgumentParser, source: str) -> None:
    p.add_argument("--amplitude-deg", type=_finite("--amplitude-deg"), help=f"A (default: {source}, else 35)")
    p.add_argument("--offset-deg", type=_finite("--offset-deg"), help=f"B (default: {source}, else 40)")
    p.add_argument("--phase-deg", type=_finite("--phase-deg"), help=f"φ0 (default: {source}, else 180)")
    p.add_argument("--rate-hz", type=_finite("--rate-hz", True), default=200.0,
                   help="set-points per second (default 200)")


def _hip(args: argparse.Namespace, found: dict[str, Any]) -> dict[str, float]:
    defaults = {"amplitude_deg": 35.0, "offset_deg": 40.0, "phase_deg": 180.0}
    return {
        key: float(getattr(args, key) if getattr(args, key) is not None else found.get(key, default))
        for key, default in defaults.items()
    }


def _open_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    kwargs: dict[str, Any] = {}
    if args.config is not None:
        doc = json.loads(args.config.read_text())
        if not isinstance(doc, dict):
            raise ValueError(f"{args.config}: expected a JSON object")
        unknown = sorted(set(doc) - set(_OPEN_KEYS))
        if unknown:
            raise ValueError(f"{args.config}: unknown keys {', '.join(unknown)}")
        kwargs.update(doc)
    for key in _OPEN_KEYS:
        value = getattr(args, key, None)
        if value is not None:
            kwargs[key] = value
    if args.port is not None:
        kwargs.pop("dry_run", None)
    if args.dry_run is not None:
        kwargs.pop("port", None)
    if "protocol" not in kwargs:
        raise ValueError("--protocol is required (or a protocol in --config)")
    if "port" not in kwargs and "dry_run" not in kwargs:
        raise ValueError("give --port DEVICE or --dry-run FILE")
    return kwargs


def _check_out(path: Path | None) -> None:
    """Refuses, before the servo moves, a ``--out`` the log could not be saved to (exit 2)."""
    if path is None:
        return
    folder = path.parent
    if path.is_dir():
        raise OSError(f"--out {path}: is a folder; give a file name")
    if not folder.is_dir():
        raise OSError(f"--out {path}: folder {folder} does not exist")
    probe = folder / f".{path.name}.probe-{os.getpid()}"
    try:
        probe.touch()
        probe.unlink()
    except OSError as e:
        raise OSError(f"--out {path}: cannot write in folder {folder}: {e.strerror or e}") from None


def _play(args: argparse.Namespace) -> int:
    policy, info = load_policy(args.results)
    _check_out(args.out)
    if args.cycles is not None:
        policy = policy[: args.cycles]
    hip = _hip(args, info)
    duration = sum(1.0 / w for w in policy if w > 0)
    print(
        f"policy: {info['source']}: {len(policy)} cycles, {duration:.2f} s; "
        f"A = {hip['amplitude_deg']}°, B = {hip['offset_deg']}°, φ0 = {hip['phase_deg']}°, {args.rate_hz} Hz",
        file=sys.stderr,
    )
    log: ServoLog | None = None
    try:
        with open_servo(**_open_kwargs(args)) as servo:
            print(f"servo: {servo.description}", file=sys.stderr)
            log = servo.play(policy, rate_hz=args.rate_hz, **hip)
    except (ServoError, KeyboardInterrupt, Terminated) as e:
        log = getattr(e, "log", None)
        raise
    finally:
        if log is not None and args.out is not None:
            log.save(args.out)
            print(f"log: {len(log)} samples saved to {args.out}", file=sys.stderr)
    c = log.cadence()
    print(
        f"sent {len(log)} set-points: mean period {c['mean_period_s'] * 1e3:.3f} ms "
        f"(jitter {c['jitter_s'] * 1e3:.3f} ms), late mean {c['late_mean_s'] * 1e3:.3f} ms, "
        f"max {c['late_max_s'] * 1e3:.3f} ms; clipped {log.clipped_count}, skipped {log.skipped}, "
        f"retries {log.retries}",
        file=sys.stderr,
    )
    return 0


def _read(args: argparse.Namespace) -> int:
    with open_servo(**_open_kwargs(args)) as servo:
        for i in range(max(args.count, 1)):
            if i:
                time.sleep(0.2)
            reading = servo.read_position()
            if reading is None:
                print("position: unknown (dry run, or no pulses on this channel)")
            else:
                raw, deg = reading
                print(f"position: raw {raw}, theta1 {deg:.2f} deg")
    return 0


def _release(args: argparse.Namespace) -> int:
    with open_servo(**_open_kwargs(args)) as servo:
        servo.release()
        print(f"released: {servo.description}", file=sys.stderr)
    return 0


def _robot_arg(spec: str) -> Robot:
    """A preset name or a robot TOML file."""
    if Path(spec).exists():
        return Robot.from_toml(spec)
    try:
        return Robot.preset(spec)
    except ValueError as e:
        raise ValueError(f"--simulate-robot = {spec!r}: neither a file nor a preset ({e})") from None


def _operator_ready(episode: int, policy: list[float]) -> None:
    print(f"episode {episode}: place the robot at the start, then press Enter (q + Enter ends the session)",
          file=sys.stderr, flush=True)
    line = sys.stdin.readline()
    if not line or line.strip().lower() in ("q", "quit"):
        raise Quit()


def _operator_outcome(max_steps: int) -> Callable[[int, list[float]], EpisodeOutcome]:
    def ask(episode: int, policy: list[float]) -> EpisodeOutcome:
        while True:
            print(f"episode {episode}: leg steps completed [distance m] (e.g. '7 1.23'; {max_steps} = all done):",
                  file=sys.stderr, flush=True)
            line = sys.stdin.readline()
            if not line or line.strip().lower() in ("q", "quit"):
                raise Quit()
            try:
                return parse_outcome(line, max_steps)
            except ValueError as e:
                print(f"  not taken: {e}; type it again", file=sys.stderr, flush=True)

    return ask


#: Attempts at the outcome command before the session stops.
OUTCOME_ATTEMPTS = 3
#: Most bytes read from the outcome command's standard output (and, apart, its standard error)
#: in one attempt: its answer is one short JSON line, so more is a fault, not an answer.
MAX_OUTCOME_BYTES = 1 << 20


class _OutputTooLong(Exception):
    """The outcome command printed more than :data:`MAX_OUTCOME_BYTES`."""


def _run_bounded(cmd: str, env: dict[str, str], timeout_s: float) -> tuple[int, bytes, bytes]:
    """Runs ``cmd`` in a shell of its own session and returns its exit status, standard output
    and standard error, each read up to :data:`MAX_OUTCOME_BYTES`. The answer is what was
    printed when the shell itself exits: a background child it left holding the pipes is not
    waited for. Past ``timeout_s`` or the byte limit the whole session is killed
    (``subprocess.TimeoutExpired``, :class:`_OutputTooLong`)."""
    proc = subprocess.Popen(cmd, shell=True, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    assert proc.stdout is not None and proc.stderr is not None
    out = {proc.stdout: bytearray(), proc.stderr: bytearray()}
    deadline = time.monotonic() + timeout_s
    try:
        with selectors.DefaultSelector() as sel:
            for pipe in out:
                sel.register(pipe, selectors.EVENT_READ)
            while sel.get_map():
                exited = proc.poll() is not None
                left = deadline - time.monotonic()
                if left <= 0 and not exited:
                    raise subprocess.TimeoutExpired(cmd, timeout_s)
                # Once the shell has exited, only what is already in the pipes is read.
                ready = sel.select(0 if exited else min(left, 0.05))
                if exited and not ready:
                    break
                for key, _ in ready:
                    chunk = os.read(key.fd, 65536)
                    if not chunk:
                        sel.unregister(key.fileobj)
                        continue
                    buf = out[key.fileobj]  # type: ignore[index]
                    buf += chunk
                    if len(buf) > MAX_OUTCOME_BYTES:
                        raise _OutputTooLong(f"it printed more than {MAX_OUTCOME_BYTES} bytes (the limit) "
                                             f"{'to standard error' if key.fileobj is proc.stderr else ''}".strip())
        return proc.wait(), bytes(out[proc.stdout]), bytes(out[proc.stderr])
    except BaseException:
        _kill_session(proc)
        raise
    finally:
        proc.stdout.close()
        proc.stderr.close()


def _kill_session(proc: subprocess.Popen[bytes]) -> None:
    """Kills the outcome command and every process of its session, and reaps the shell."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except OSError:
        pass  # already gone
    proc.wait()


def _command_outcome(cmd: str, timeout_s: float, max_steps: int) -> Callable[[int, list[float]], EpisodeOutcome]:
    def run(episode: int, policy: list[float]) -> EpisodeOutcome:
        env = dict(os.environ, HOPPER_EPISODE=str(episode), HOPPER_POLICY=json.dumps(policy))
        why = ""
        for attempt in range(1, OUTCOME_ATTEMPTS + 1):
            last = ""
            try:
                status, stdout, stderr = _run_bounded(cmd, env, timeout_s)
                lines = [ln for ln in stdout.decode(errors="replace").splitlines() if ln.strip()]
                if status != 0:
                    why = f"exit status {status}: {stderr.decode(errors='replace').strip()[-200:]}"
                elif not lines:
                    why = "it printed nothing"
                else:
                    last = lines[-1]
                    doc = json.loads(last)
                    if not isinstance(doc, dict) or not ("cycles" in doc or "steps" in doc):
                        raise ValueError('expected an object like {"cycles": 7, "distance": 1.23} '
                                         '("steps", the old name of "cycles", is read too)')
                    cycles = doc["cycles"] if "cycles" in doc else doc["steps"]
                    return outcome_of(cycles, doc.get("distance", 0.0), max_steps)
            except subprocess.TimeoutExpired:
                why = f"no answer within {timeout_s} s"
            except _OutputTooLong as e:
                why = str(e)
            except RecursionError:
                why = f"its output {last[:80]!r} is not an outcome: JSON nested too deeply"
            except ValueError as e:
                why = f"its output {last[:80]!r} is not an outcome: {e}"
            print(f"episode {episode}: outcome command failed ({why}); attempt {attempt} of {OUTCOME_ATTEMPTS}",
                  file=sys.stderr, flush=True)
        raise OutcomeFailed(f"--outcome-cmd failed {OUTCOME_ATTEMPTS} times for episode {episode} ({why}); "
                            "every episode before it is in the journal: fix the command and --resume")

    return run


class OutcomeFailed(RuntimeError):
    """The outcome command failed every attempt."""


def _executed(o: EpisodeOutcome) -> int:
    """Cycles a simulated robot executed: a real one would be caught where it fell."""
    return o.cycles + int(o.failed)


def _learn(args: argparse.Namespace) -> int:
    if args.resume is not None:
        for flag in ("init", "learner", "simulate_robot", "y0"):
            if getattr(args, flag) is not None:
                raise ValueError(f"--{flag.replace('_', '-')}: not with --resume (the journal's is used)")
    elif args.journal.exists():
        raise ValueError(f"--journal {args.journal}: exists; continue it with --resume {args.journal}")
    # Locked before anything else opens (the servo's port above all): a second session on the
    # same journal is refused here. A new journal that gets no header is removed on the way out.
    with lock_journal(args.resume or args.journal, create=args.resume is None) as lock:
        return _learn_locked(args, lock)


def _learn_locked(args: argparse.Namespace, lock: JournalLock) -> int:
    if args.resume is not None:
        header = read_journal(lock.path).header
        sim_spec, y0 = header.get("simulate_robot"), header.get("y0", 0.03)
        learner = Learner(**header["learner"], q=header["q0"])
        hip, init, seed = header.get("hip"), header.get("init"), header["seed"]
    else:
        init, found, y0 = None, {}, 0.03
        if args.init is not None:
            learner, info = warm_start(args.init)
            init, found, y0 = info["spec"], info["hip"], info["start"]["y0"]
            print(f"warm start: {info['source']}", file=sys.stderr)
        elif args.learner is not None:
            cfg = json.loads(_hopper.campaign_config(None, None, 1, 1, str(args.learner), 0, 0.03, 0.0).to_json())
            learner = Learner(**cfg["learner"])
        else:
            learner = Learner()
        hip, seed, sim_spec = _hip(args, found), args.seed, args.simulate_robot
        y0 = args.y0 if args.y0 is not None else y0
    max_steps = learner.max_steps
    play_cycles = None
    if sim_spec is not None:
        outcome = simulated_outcome(_robot_arg(sim_spec), y0=y0)
        play_cycles = _executed

        ready = None
    elif args.outcome_cmd is not None:
        outcome, ready = _command_outcome(args.outcome_cmd, args.outcome_timeout_s, max_steps), None
    else:
        outcome, ready = _operator_outcome(max_steps), _operator_ready
    servo_kwargs: dict[str, Any] | None = None
    if sim_spec is None or not args.no_playback:
        if sim_spec is not None and args.config is None and args.port is None and args.dry_run is None:
            # A simulated robot: the stream goes nowhere, but through the whole player.
            servo_kwargs = {"protocol": args.protocol or PROTOCOLS[0], "dry_run": os.devnull}
        else:
            servo_kwargs = _open_kwargs(args)

    def report(doc: dict[str, Any]) -> None:
        cycles = doc["cycles"] if "cycles" in doc else doc["steps"]  # "steps" in a resumed /2 journal
        print(f"episode {doc['episode']}: {cycles} steps, {doc['distance']:.3f} m", file=sys.stderr, flush=True)

    extra = {"simulate_robot": sim_spec, "y0": y0, "rate_hz": args.rate_hz}
    common = dict(learner=learner, seed=seed, hip=hip, rate_hz=args.rate_hz, header_extra=extra, ready=ready,
                  play_cycles=play_cycles, on_episode=report, journal=lock,
                  resume=args.resume is not None)
    if init is not None:
        extra["init"] = init
    if servo_kwargs is None:
        result = learn(args.episodes, outcome, **common)
    else:
        with open_servo(**servo_kwargs) as hip_servo:
            print(f"servo: {hip_servo.description}", file=sys.stderr)
            result = learn(args.episodes, outcome, servo=hip_servo, **common)
    best = max((d["cycles"] if "cycles" in d else d["steps"] for d in result.episodes), default=0)
    state = "ended by the operator" if result.quit else "done"
    print(f"{state}: {len(result.episodes)} episodes in {args.resume or args.journal}, most steps {best}",
          file=sys.stderr)
    return 0


def _replaceable_overlay(path: Path) -> bool:
    """Whether ``path`` is absent, empty, or an overlay an earlier ``identify`` wrote (its header line)."""
    try:
        with path.open("rb") as f:
            head = f.read(len(OVERLAY_HEADER.encode()))
    except FileNotFoundError:
        return True
    return head in (b"", OVERLAY_HEADER.encode())


def _identify(args: argparse.Namespace) -> int:
    if args.robot is not None and args.preset is not None:
        raise ValueError("--robot and --preset: give one")
    robot = Robot.from_toml(args.robot) if args.robot else Robot.preset(args.preset) if args.preset else Robot()
    out_dir = args.out.parent if str(args.out.parent) else Path(".")
    if args.out.is_dir() or not os.access(out_dir, os.W_OK):
        raise OSError(f"--out {args.out}: cannot be written")
    if not args.force and not _replaceable_overlay(args.out):
        raise FileExistsError(f"--out {args.out}: holds a file identify did not write: give another file, "
                              "or --force to replace it")
    fit = identify(ServoLog.load(args.log), robot)
    print(f"fit over {fit.samples} samples: Kp = {fit.kp:.4g} N·m/rad, Kd = {fit.kd:.4g} N·m·s/rad, "
          f"delay = {fit.delay_s * 1e3:.2f} ms; RMS error {math.degrees(fit.rms_before_rad):.3f}° with the "
          f"robot's values, {math.degrees(fit.rms_after_rad):.3f}° fitted", file=sys.stderr)
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=args.out.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(fit.overlay_toml(str(args.log)))
    os.replace(tmp, args.out)
    print(f"wrote {args.out} (use it with --robot, or merge its [hip] into your robot.toml)", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    run = {"play": _play, "read": _read, "release": _release, "learn": _learn, "identify": _identify}[args.command]
    previous = {sig: signal.signal(sig, _terminate) for sig in ENDING_SIGNALS}
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, _interrupt)
    try:
        return run(args)
    except Terminated as e:
        print(f"ended by {e}; the servo was made safe", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print("interrupted; the servo was made safe", file=sys.stderr)
        return 130
    except OutcomeFailed as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except ServoError as e:
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    except (ValueError, TypeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
