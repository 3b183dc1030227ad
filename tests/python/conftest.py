"""Shared fixtures: the CLI binary and a scratch folder."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def hopper_bin() -> Path:
    """The ``hopper`` CLI: $HOPPER_BIN, else target/release/hopper, built if missing."""
    env = os.environ.get("HOPPER_BIN")
    if env:
        return Path(env)
    path = ROOT / "target" / "release" / "hopper"
    if not path.exists():
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.skip("no cargo to build the CLI")
        subprocess.run([cargo, "build", "--release", "-q", "-p", "hopper-cli"], cwd=ROOT, check=True)
    return path


def run_cli(bin_path: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Runs the CLI and returns the finished process (text output)."""
    return subprocess.run([str(bin_path), *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def wait_for(condition, what: str, limit_s: float = 60.0) -> None:
    """Polls `condition` every 10 ms until it holds; fails naming `what` after `limit_s` s (a bound
    on a hung process, not a timing assertion)."""
    deadline = time.monotonic() + limit_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.01)


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt in this process for the test, whatever the test runner
    inherited: a shell starts a background job (``nohup ./scripts/test.sh &``) with SIGINT
    ignored, and Python then leaves it ignored, so ``_thread.interrupt_main`` does nothing. A test
    that sends SIGINT sets up what it sends; the runner's disposition is restored after it."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def default_sigint() -> None:
    """``preexec_fn`` for a child that a test will send SIGINT: its default disposition back (a
    background test run hands its children SIGINT ignored), so the child's Python raises
    KeyboardInterrupt on it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
