"""Learning on the robot (``python -m hopper.servo learn``): the loop on the pty emulator with
scripted outcomes, crash safety (kill -9, torn lines, resume), signals, outcome commands, warm
start, and the simulated robot standing in for the real one.

No assertion here is on wall-clock time: the tests wait for events (journal lines, commands
the emulated servo received), with generous limits only so that a broken build cannot hang.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import hopper  # noqa: E402
from conftest import wait_for
from hopper import servo  # noqa: E402
from hopper.servo import learning  # noqa: E402
from servo_emulator import DynamixelEmulator

# Short episodes on the emulator: 3 leg steps at 4-5 Hz, under a second of streaming each.
LEARN_TOML = 'actions_hz = [4.0, 5.0]\nmax_steps = 3\n'
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
# An outcome that depends on the policy played: leading 4 Hz steps completed, 0.1 m each.
OUTCOME_SCRIPT = """
import json, os
policy = json.loads(os.environ["HOPPER_POLICY"])
steps = 0
while steps < len(policy) and policy[steps] == 4.0:
    steps += 1
print("tracker: done")
print(json.dumps({"steps": steps, "distance": 0.1 * steps + 0.01 * int(os.environ["HOPPER_EPISODE"])}))
"""


def cli(*args, stdin=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "hopper.servo", *map(str, args)], input=stdin,
                          capture_output=True, text=True, timeout=timeout, env=ENV)


def spawn(*args):
    return subprocess.Popen([sys.executable, "-m", "hopper.servo", *map(str, args)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def emulator():
    # 2503 units = 39.99°: where the first target is, so the rate limit changes nothing.
    return DynamixelEmulator(position=2503)


def port_args(emu):
    return ["--protocol", "dynamixel", "--port", emu.port, "--timeout-s", "0.2", "--max-rate-deg-s", "5000",
            "--min-angle-deg", "-10", "--max-angle-deg", "90"]


def journal_lines(path):
    return path.read_bytes().split(b"\n")[:-1] if path.exists() else []


def torque_off_last(emu):
    wait_for(lambda: emu.of_kind("torque") and emu.of_kind("torque")[-1].value == 0, "torque off", 5)
    with emu._lock:
        commands = [r for r in emu.received if r.kind in ("goal", "torque")]
    return commands[-1].kind == "torque" and commands[-1].value == 0


@pytest.fixture()
def learn_toml(tmp_path):
    p = tmp_path / "learn.toml"
    p.write_text(LEARN_TOML)
    return p


@pytest.fixture()
def outcome_cmd(tmp_path):
    script = tmp_path / "tracker.py"
    script.write_text(OUTCOME_SCRIPT)
    return f"{sys.executable} {script}"


def replay(journal):
    """Q recomputed from the journal's header, actions and outcomes with the core learner."""
    lines = [json.loads(x) for x in journal_lines(journal)]
    learner = hopper.Learner(**lines[0]["learner"], q=lines[0]["q0"])
    for d in lines[1:]:
        learner.update(d["actions"], d["cycles"], d["failed"], d["distance"])
    return learner.q.tolist()


# ---------------------------------------------------------------------------------------------
# The learner is the campaign's


def test_a_simulated_robot_session_is_a_campaign_run_bit_for_bit():
    cfg = {"max_steps": 10, "actions_hz": [2.3, 2.5, 2.7, 2.9]}
    result = servo.learn(12, learning.simulated_outcome(hopper.Robot()), learner=hopper.Learner(**cfg), seed=7)
    campaign = hopper.optimize(seeds=1, episodes=12, config=cfg, seed=7, jobs=1)
    run = campaign.runs[0]
    assert result.q == run.q.tolist()
    assert [d["cycles"] for d in result.episodes] == list(run.cycles)
    assert [d["distance"] for d in result.episodes] == list(run.distance)


# ---------------------------------------------------------------------------------------------
# The loop on the emulator


def test_full_loop_with_operator_lines_on_the_emulator(tmp_path, learn_toml):
    journal = tmp_path / "run.jsonl"
    # Enter, an outcome; Enter, a bad line then a good one; Enter, steps only.
    lines = "\n2 0.25\n\nseven\n3 0.4\n\n1\n"
    with emulator() as emu:
        proc = cli("learn", "--journal", journal, "--episodes", 3, "--learner", learn_toml, *port_args(emu),
                   stdin=lines)
        assert proc.returncode == 0, proc.stderr
        assert "not taken: steps = 'seven'" in proc.stderr
        assert torque_off_last(emu)
        torque = [r.value for r in emu.of_kind("torque")]
        goals = emu.of_kind("goal")
    docs = [json.loads(x) for x in journal_lines(journal)]
    assert docs[0]["schema"] == learning.JOURNAL_SCHEMA and docs[0]["learner"]["max_cycles"] == 3
    eps = docs[1:]
    assert [(d["cycles"], d["distance"], d["failed"]) for d in eps] == [
        (2, 0.25, True), (3, 0.4, False), (1, 0.0, True)]
    # Every policy is played in full on the real loop: 3 cycles at the policy's frequencies.
    omegas = hopper.Learner(**docs[0]["learner"]).omegas
    samples = sum(int(np.ceil(200 * np.sum(1 / omegas(d["actions"])) - 1e-9)) for d in eps)
    assert 0 < len(goals) <= samples  # a loaded host may skip stale samples, never add any
    # Torque on for each play and off after it, and off once more at the end of the session.
    assert torque[:6] == [1, 0, 1, 0, 1, 0] and set(torque[6:]) == {0}
    assert eps[-1]["q"] == replay(journal)
    # What the learner draws next is where the journal says its stream stands.
    rng = hopper.Rng.at(0, 0, eps[0]["word_pos"])
    learner = hopper.Learner(**docs[0]["learner"], q=eps[0]["q"])
    assert [int(a) for a in learner.propose(rng)] == eps[1]["actions"]


def test_q_at_the_prompt_ends_the_session_cleanly(tmp_path, learn_toml):
    journal = tmp_path / "run.jsonl"
    with emulator() as emu:
        proc = cli("learn", "--journal", journal, "--episodes", 5, "--learner", learn_toml, *port_args(emu),
                   stdin="\n2\nq\n")
        assert proc.returncode == 0, proc.stderr
        assert "ended by the operator: 1 episodes" in proc.stderr
        assert torque_off_last(emu)
    assert len(journal_lines(journal)) == 2


def test_kill_9_mid_episode_then_resume_gives_the_uninterrupted_session(tmp_path, learn_toml, outcome_cmd):
    common = ["--episodes", 5, "--learner", learn_toml, "--outcome-cmd", outcome_cmd]
    whole, cut = tmp_path / "whole.jsonl", tmp_path / "cut.jsonl"
    with emulator() as emu:
        proc = cli("learn", "--journal", whole, *common, *port_args(emu))
        assert proc.returncode == 0, proc.stderr
    with emulator() as emu:
        p = spawn("learn", "--journal", cut, *common, *port_args(emu))
        try:
            wait_for(lambda: len(journal_lines(cut)) == 3, "two episodes in the journal")
            goals_then = len(emu.of_kind("goal"))
            wait_for(lambda: len(emu.of_kind("goal")) > goals_then + 5, "the third episode streaming")
            p.kill()
            p.wait(timeout=30)
        finally:
            p.kill()
        assert p.returncode == -signal.SIGKILL
        assert len(journal_lines(cut)) == 3  # the interrupted episode was not recorded
        proc = cli("learn", "--resume", cut, "--episodes", 5, "--outcome-cmd", outcome_cmd, *port_args(emu))
        assert proc.returncode == 0, proc.stderr
        assert torque_off_last(emu)
    assert cut.read_bytes() == whole.read_bytes()


@pytest.mark.parametrize("sig, where", [(signal.SIGTERM, "play"), (signal.SIGHUP, "play"), (signal.SIGTERM, "prompt"),
                                        (signal.SIGHUP, "prompt"), (signal.SIGQUIT, "play"),
                                        (signal.SIGUSR1, "prompt")])
def test_sigterm_and_sighup_turn_torque_off(tmp_path, learn_toml, sig, where):
    journal = tmp_path / "run.jsonl"
    with emulator() as emu:
        p = spawn("learn", "--journal", journal, "--episodes", 3, "--learner", learn_toml, *port_args(emu))
        try:
            p.stdin.write("\n")
            p.stdin.flush()
            if where == "play":
                wait_for(lambda: len(emu.of_kind("goal")) > 10, "streaming")
            else:
                # The play is over (torque went off) and the outcome prompt waits.
                wait_for(lambda: [r.value for r in emu.of_kind("torque")][-2:] == [1, 0], "the end of the play")
            p.send_signal(sig)
            _, err = p.communicate(timeout=30)
        finally:
            p.kill()
        assert p.returncode == 128 + sig, err
        assert f"ended by {signal.Signals(sig).name}; the servo was made safe" in err
        assert torque_off_last(emu)
        goals = len(emu.of_kind("goal"))
        time.sleep(0.1)
        assert len(emu.of_kind("goal")) == goals  # nothing streams after the exit
    assert len(journal_lines(journal)) == 1 and learning.read_journal(journal).episodes == []


# ---------------------------------------------------------------------------------------------
# The journal


def test_a_torn_last_line_is_dropped_with_a_message_and_resume_is_exact(tmp_path, learn_toml):
    whole, torn = tmp_path / "whole.jsonl", tmp_path / "torn.jsonl"
    sim = ["--simulate-robot", "calibrated", "--no-playback", "--learner", learn_toml]
    proc = cli("learn", "--journal", whole, "--episodes", 6, *sim)
    assert proc.returncode == 0, proc.stderr
    lines = journal_lines(whole)
    assert len(lines) == 7
    torn.write_bytes(b"\n".join(lines[:4]) + b"\n" + lines[4][: len(lines[4]) // 2])
    j = learning.read_journal(torn)
    assert len(j.episodes) == 3 and "cut off mid-write" in j.dropped
    proc = cli("learn", "--resume", torn, "--episodes", 6, "--no-playback")
    assert proc.returncode == 0, proc.stderr
    assert "cut off mid-write; it is dropped" in proc.stderr
    assert torn.read_bytes() == whole.read_bytes()


def test_a_damaged_or_edited_journal_is_refused(tmp_path, learn_toml):
    whole = tmp_path / "whole.jsonl"
    proc = cli("learn", "--journal", whole, "--episodes", 4, "--simulate-robot", "calibrated", "--no-playback",
               "--learner", learn_toml)
    assert proc.returncode == 0, proc.stderr
    lines = journal_lines(whole)
    bad = tmp_path / "bad.jsonl"
    bad.write_bytes(b"\n".join(lines[:2] + [lines[2][:-5]] + lines[3:]) + b"\n")
    proc = cli("learn", "--resume", bad, "--episodes", 6)
    assert proc.returncode == 2 and "line 3 is corrupted" in proc.stderr, proc.stderr
    doc = json.loads(lines[2])
    doc["distance"] += 1.0
    edited = tmp_path / "edited.jsonl"
    edited.write_bytes(b"\n".join(lines[:2] + [json.dumps(doc).encode()] + lines[3:]) + b"\n")
    proc = cli("learn", "--resume", edited, "--episodes", 6)
    assert proc.returncode == 2 and "line 3: distance = " in proc.stderr and "digest" in proc.stderr, proc.stderr
    # The same edit with the digest made anew: the replay of Q still refuses it.
    edited.write_bytes(b"\n".join(lines[:2] + [resigned(doc)] + lines[3:]) + b"\n")
    proc = cli("learn", "--resume", edited, "--episodes", 6)
    assert proc.returncode == 2 and "line 3: its Q is not what its outcome gives" in proc.stderr, proc.stderr
    proc = cli("learn", "--journal", whole, "--episodes", 6, "--simulate-robot", "calibrated", "--no-playback")
    assert proc.returncode == 2 and "exists; continue it with --resume" in proc.stderr
    assert whole.read_bytes() == b"\n".join(lines) + b"\n"


def resigned(doc):
    """A journal line of ``doc`` with its digest made anew, as an editor who knew the format would."""
    plain = {k: v for k, v in doc.items() if k != "digest"}
    return learning._line(plain)[:-1]


def cold_journal(tmp_path, learn_toml, name="whole.jsonl", episodes=4):
    path = tmp_path / name
    proc = cli("learn", "--journal", path, "--episodes", episodes, "--simulate-robot", "calibrated", "--no-playback",
               "--learner", learn_toml, "--amplitude-deg", "35")
    assert proc.returncode == 0, proc.stderr
    return path, journal_lines(path)


@pytest.mark.parametrize("key, value", [("seed", 1), ("stream", 3), ("simulate_robot", "paper"), ("y0", 0.05),
                                        ("hip", {"amplitude_deg": 80.0, "offset_deg": 40.0, "phase_deg": 180.0})])
def test_an_edited_header_is_refused_naming_the_field(tmp_path, learn_toml, key, value):
    whole, lines = cold_journal(tmp_path, learn_toml)
    header = json.loads(lines[0])
    assert key in header and header[key] != value
    header[key] = value
    edited = tmp_path / "edited.jsonl"
    edited.write_bytes(b"\n".join([json.dumps(header).encode()] + lines[1:]) + b"\n")
    proc = cli("learn", "--resume", edited, "--episodes", 6)
    assert proc.returncode == 2 and f"line 1: {key} = " in proc.stderr and "digest" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and edited.read_bytes().count(b"\n") == len(lines)
    if key in ("seed", "stream"):
        # With the digest made anew: the draws replayed from the new seed or stream differ.
        edited.write_bytes(b"\n".join([resigned(header)] + lines[1:]) + b"\n")
        proc = cli("learn", "--resume", edited, "--episodes", 6)
        assert proc.returncode == 2 and "line 2: actions are not what the header's seed and stream draw" in \
            proc.stderr, proc.stderr


@pytest.mark.parametrize("word_pos", ["+1", 2**80, -5, True, "12"])
def test_an_edited_word_pos_is_refused_in_one_line(tmp_path, learn_toml, word_pos):
    whole, lines = cold_journal(tmp_path, learn_toml)
    doc = json.loads(lines[-1])
    doc["word_pos"] = doc["word_pos"] + 1 if word_pos == "+1" else word_pos
    edited = tmp_path / "edited.jsonl"
    for line in (json.dumps(doc).encode(), resigned(doc)):
        edited.write_bytes(b"\n".join(lines[:-1] + [line]) + b"\n")
        proc = cli("learn", "--resume", edited, "--episodes", 6)
        assert proc.returncode == 2, proc.stderr
        assert f"line {len(lines)}: word_pos = " in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_journal_without_digests_is_not_resumed(tmp_path, learn_toml):
    whole, lines = cold_journal(tmp_path, learn_toml)
    docs = [json.loads(line) for line in lines]
    for d in docs:
        d.pop("digest")
    docs[0]["schema"] = "hopper.robot-learn/1"
    old = tmp_path / "old.jsonl"
    old.write_text("".join(json.dumps(d) + "\n" for d in docs))
    proc = cli("learn", "--resume", old, "--episodes", 6)
    assert proc.returncode == 2 and "hopper.robot-learn/1" in proc.stderr and "without digests" in proc.stderr


def test_a_second_session_on_a_journal_is_refused_and_a_killed_one_leaves_it_resumable(tmp_path, learn_toml,
                                                                                        outcome_cmd):
    # The first session's outcome command waits for a go file: it holds the journal meanwhile.
    go = tmp_path / "go"
    waiting = tmp_path / "waiting.py"
    waiting.write_text(f"import pathlib, runpy, time\nwhile not pathlib.Path({str(go)!r}).exists():\n"
                       f"    time.sleep(0.01)\nrunpy.run_path({str(tmp_path / 'tracker.py')!r})\n")
    journal, whole = tmp_path / "run.jsonl", tmp_path / "whole.jsonl"
    proc = cli("learn", "--journal", whole, "--episodes", 4, "--learner", learn_toml, "--outcome-cmd", outcome_cmd,
               *DRY)
    assert proc.returncode == 0, proc.stderr
    first = spawn("learn", "--journal", journal, "--episodes", 4, "--learner", learn_toml, "--outcome-cmd",
                  f"{sys.executable} {waiting}", *DRY)
    try:
        wait_for(lambda: len(journal_lines(journal)) == 1, "the first session's header")
        for _ in range(2):  # refused while it waits, whatever it is doing
            proc = cli("learn", "--resume", journal, "--episodes", 4, "--outcome-cmd", outcome_cmd, *DRY)
            assert proc.returncode == 2, proc.stderr
            assert f"in use by another learning session (process {first.pid}" in proc.stderr, proc.stderr
            assert "Traceback" not in proc.stderr
        go.touch()
        wait_for(lambda: len(journal_lines(journal)) == 3, "two episodes in the journal")
        go.unlink()
        time.sleep(0.2)  # the third episode waits for its outcome
        first.kill()
        first.wait(timeout=30)
    finally:
        first.kill()
    lines = journal_lines(journal)
    assert len(lines) in (3, 4)
    proc = cli("learn", "--resume", journal, "--episodes", 4, "--outcome-cmd", outcome_cmd, *DRY)
    assert proc.returncode == 0, proc.stderr
    assert journal.read_bytes() == whole.read_bytes()


def test_a_journal_is_refused_while_another_process_holds_it_from_python(tmp_path, learn_toml):
    journal, _ = cold_journal(tmp_path, learn_toml, episodes=2)
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom hopper.servo import learning\n"
                               f"lock = learning.lock_journal({str(journal)!r})\nprint('held', flush=True)\n"
                               "sys.stdin.read()\n"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env=ENV)
    try:
        assert holder.stdout.readline().strip() == "held"
        robot = hopper.Robot.preset("calibrated")
        with pytest.raises(OSError, match=f"in use by another learning session \\(process {holder.pid}"):
            learning.learn(4, learning.simulated_outcome(robot), journal=journal, resume=True)
    finally:
        holder.communicate("")
    before = journal.read_bytes()
    result = learning.learn(3, learning.simulated_outcome(hopper.Robot.preset("calibrated")), journal=journal,
                            resume=True)
    assert len(result.episodes) == 3 and journal.read_bytes().startswith(before)


def test_a_bad_start_leaves_no_journal_and_the_same_command_can_be_given_again(tmp_path, learn_toml):
    journal = tmp_path / "run.jsonl"
    common = ["--journal", journal, "--episodes", 2, "--learner", learn_toml, "--simulate-robot", "calibrated",
              "--no-playback"]
    proc = cli("learn", *common, "--y0", "10")
    assert proc.returncode == 2 and "y0 = 10" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not journal.exists()
    proc = cli("learn", *common, "--y0", "0.03")
    assert proc.returncode == 0, proc.stderr
    assert len(journal_lines(journal)) == 3


# ---------------------------------------------------------------------------------------------
# Outcome commands


def test_an_outcome_command_that_prints_garbage_is_run_again(tmp_path, learn_toml, outcome_cmd):
    # The first attempt of every episode prints garbage; the second answers.
    flaky = tmp_path / "flaky.py"
    flaky.write_text(
        "import os, pathlib, runpy, sys\n"
        f"mark = pathlib.Path({str(tmp_path)!r}) / ('tried-' + os.environ['HOPPER_EPISODE'])\n"
        "if not mark.exists():\n    mark.touch()\n    print('{steps: seven}')\n    sys.exit(0)\n"
        f"runpy.run_path({str(tmp_path / 'tracker.py')!r})\n"
    )
    journal, plain = tmp_path / "run.jsonl", tmp_path / "plain.jsonl"
    sim = ["--episodes", 3, "--learner", learn_toml]
    with emulator() as emu:
        proc = cli("learn", "--journal", journal, *sim, "--outcome-cmd", f"{sys.executable} {flaky}", *port_args(emu))
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr.count("is not an outcome") == 3
        proc = cli("learn", "--journal", plain, *sim, "--outcome-cmd", outcome_cmd, *port_args(emu))
        assert proc.returncode == 0, proc.stderr
    assert journal.read_bytes() == plain.read_bytes()


def test_an_outcome_command_that_keeps_failing_stops_the_session_and_loses_nothing(tmp_path, learn_toml,
                                                                                    outcome_cmd):
    failing = tmp_path / "failing.py"
    failing.write_text(
        "import os, runpy, sys\n"
        "if os.environ['HOPPER_EPISODE'] == '1':\n    print('camera lost', file=sys.stderr)\n    sys.exit(3)\n"
        f"runpy.run_path({str(tmp_path / 'tracker.py')!r})\n"
    )
    journal, plain = tmp_path / "run.jsonl", tmp_path / "plain.jsonl"
    with emulator() as emu:
        proc = cli("learn", "--journal", journal, "--episodes", 3, "--learner", learn_toml,
                   "--outcome-cmd", f"{sys.executable} {failing}", *port_args(emu))
        assert proc.returncode == 1
        assert "exit status 3: camera lost" in proc.stderr and "fix the command and --resume" in proc.stderr
        assert proc.stderr.count("attempt") == 3
        assert torque_off_last(emu)
        assert len(journal_lines(journal)) == 2
        proc = cli("learn", "--resume", journal, "--episodes", 3, "--outcome-cmd", outcome_cmd, *port_args(emu))
        assert proc.returncode == 0, proc.stderr
        proc = cli("learn", "--journal", plain, "--episodes", 3, "--learner", learn_toml, "--outcome-cmd",
                   outcome_cmd, *port_args(emu))
        assert proc.returncode == 0, proc.stderr
    assert journal.read_bytes() == plain.read_bytes()


DRY = ["--protocol", "dynamixel", "--dry-run", os.devnull, "--max-rate-deg-s", "5000", "--min-angle-deg", "-10",
       "--max-angle-deg", "90"]


@pytest.mark.parametrize("printed, words", [
    # Endless output: read up to the limit, then the command is killed.
    ("while True:\n    sys.stdout.write('y' * 65536)", "printed more than 1048576 bytes (the limit)"),
    ("print('{\"steps\": 1, \"distance\": ' + '9' * 400 + '}')", "distance = 999999999999... (400 digits)"),
    ("print('[' * 100000 + ']' * 100000)", "JSON nested too deeply"),
])
def test_an_outcome_command_gone_wrong_is_a_one_line_fault(tmp_path, learn_toml, printed, words):
    cmd = tmp_path / "cmd.py"
    cmd.write_text(f"import sys\n{printed}\n")
    journal = tmp_path / "run.jsonl"
    proc = cli("learn", "--journal", journal, "--episodes", 2, "--learner", learn_toml, "--outcome-cmd",
               f"{sys.executable} {cmd}", "--outcome-timeout-s", "60", *DRY)
    assert proc.returncode == 1, proc.stderr
    attempts = [ln for ln in proc.stderr.splitlines() if "attempt" in ln]
    assert len(attempts) == 3 and all(words in ln for ln in attempts), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert "fix the command and --resume" in proc.stderr
    assert len(journal_lines(journal)) == 1 and learning.read_journal(journal).episodes == []


def test_a_background_child_of_the_outcome_command_does_not_discard_its_answer(tmp_path, learn_toml, outcome_cmd):
    # The command answers at once but leaves a child holding its output open for 20 s, longer
    # than the 5 s allowed: the answer counts when the command itself exits.
    journal, plain = tmp_path / "run.jsonl", tmp_path / "plain.jsonl"
    common = ["--episodes", 2, "--learner", learn_toml, "--outcome-timeout-s", "5", *DRY]
    proc = cli("learn", "--journal", journal, "--outcome-cmd", f"sleep 20 & {outcome_cmd}", *common)
    assert proc.returncode == 0, proc.stderr
    assert "outcome command failed" not in proc.stderr, proc.stderr
    proc = cli("learn", "--journal", plain, "--outcome-cmd", outcome_cmd, *common)
    assert proc.returncode == 0, proc.stderr
    assert journal.read_bytes() == plain.read_bytes()


# ---------------------------------------------------------------------------------------------
# Warm start and the simulated robot


def test_warm_start_from_a_campaign_and_a_simulated_robot(tmp_path):
    campaign = hopper.optimize(seeds=3, episodes=10, config={"max_steps": 6}, seed=2, jobs=1)
    results = tmp_path / "results.json"
    campaign.save(results)
    journal = tmp_path / "run.jsonl"
    dry = tmp_path / "stream.txt"
    proc = cli("learn", "--init", f"{results}#1", "--journal", journal, "--episodes", 2,
               "--simulate-robot", "paper", "--protocol", "maestro", "--dry-run", dry)
    assert proc.returncode == 0, proc.stderr
    assert f"warm start: {results} run 1" in proc.stderr
    docs = [json.loads(x) for x in journal_lines(journal)]
    assert docs[0]["q0"] == campaign.runs[1].q.tolist()
    assert docs[0]["learner"] == json.loads(results.read_text())["config"]["learner"]
    assert docs[0]["init"] == f"{results}#1" and docs[0]["simulate_robot"] == "paper"
    # The outcome is the paper robot's; the stream played just the executed cycles.
    for d in docs[1:]:
        steps, failed, distance = hopper.run_episode(d["policy_hz"], robot=hopper.Robot.preset("paper"))
        assert (d["cycles"], d["failed"], d["distance"]) == (steps, failed, distance)
    rows = [r for r in dry.read_text().splitlines() if not r.startswith("#")]
    targets = [r for r in rows if r.split()[2] == "84"]
    assert len(targets) > 10
    bad = cli("learn", "--init", f"{results}#7", "--journal", tmp_path / "x.jsonl", "--simulate-robot", "paper")
    assert bad.returncode == 2 and "is not among the finished runs (0, 1, 2)" in bad.stderr
    assert not (tmp_path / "x.jsonl").exists()


def test_a_warm_start_checks_the_campaigns_digests(tmp_path: Path) -> None:
    """`learn --init` reads a campaign as every reader does: an edited config or Q is refused,
    naming the digest; the file as written warm-starts."""
    path = tmp_path / "c.json"
    hopper.optimize(runs=2, episodes=2, config={"max_steps": 6}, jobs=1).save(path)
    learner, info = learning.warm_start(path)
    assert info["spec"].endswith(f"#{json.loads(path.read_text())['summary']['best_run']}")
    doc = json.loads(path.read_text())
    doc["config"]["learner"]["alpha"] = 0.9
    (tmp_path / "alpha.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="alpha.json.*config_digest"):
        learning.warm_start(tmp_path / "alpha.json")
    doc = json.loads(path.read_text())
    doc["runs"][0]["q"][0][0] = 99.0
    (tmp_path / "q.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="q.json.*digest"):
        learning.warm_start(tmp_path / "q.json")


FIXTURES = Path(__file__).resolve().parents[2] / "crates" / "hopper-cli" / "tests" / "e2e" / "fixtures"


def test_a_journal_of_revision_2_resumes_in_its_own_keys_to_the_same_q(tmp_path):
    # Written by the module from before the leg cycles were named so (the fixtures' README): each
    # line's "steps", the header learner's "max_steps".
    path = tmp_path / "j.jsonl"
    shutil.copy(FIXTURES / "robot-learn-2.jsonl", path)
    old = [json.loads(x) for x in journal_lines(path)]
    assert old[0]["schema"] == learning.JOURNAL_SCHEMA_2 and old[0]["learner"]["max_steps"] == 4
    assert all("steps" in d and "cycles" not in d for d in old[1:])
    assert len(learning.read_journal(path).episodes) == 3
    robot = hopper.Robot()
    resumed = servo.learn(5, learning.simulated_outcome(robot), journal=path, resume=True)
    cfg = {"max_cycles": 4, "actions_hz": [2.3, 2.5, 2.7, 2.9]}
    fresh = servo.learn(5, learning.simulated_outcome(robot), learner=hopper.Learner(**cfg), seed=5,
                        journal=tmp_path / "fresh.jsonl")
    assert resumed.q == fresh.q
    docs = [json.loads(x) for x in journal_lines(path)]
    assert docs[0]["schema"] == learning.JOURNAL_SCHEMA_2 and all("steps" in d for d in docs[1:])
    new = [json.loads(x) for x in journal_lines(tmp_path / "fresh.jsonl")]
    assert new[0]["schema"] == learning.JOURNAL_SCHEMA and all("cycles" in d for d in new[1:])
    assert [d["steps"] for d in docs[1:]] == [d["cycles"] for d in new[1:]]
    # An edited older line is refused naming the field.
    lines = journal_lines(path)
    edited = json.loads(lines[2])
    edited["steps"] += 1
    (tmp_path / "edited.jsonl").write_bytes(b"\n".join([*lines[:2], json.dumps(edited).encode(), *lines[3:]]) + b"\n")
    with pytest.raises(ValueError, match="line 3: steps = "):
        learning.read_journal(tmp_path / "edited.jsonl")
