"""hopper.return_map, hopper.sweep, hopper.fixed_points: byte equality with the CLI commands,
the arrays, and argument errors."""

from __future__ import annotations

import json
from pathlib import Path

import hopper
import numpy as np
import pytest
from conftest import ROOT, run_cli


def _cli(hopper_bin: Path, tmp_path: Path, *args: str) -> bytes:
    p = run_cli(hopper_bin, *args, "--out", "a.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    return (tmp_path / "a.json").read_bytes()


def test_return_map_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    expected = _cli(hopper_bin, tmp_path, "return-map", "--y0", "0.01,0.05", "--xdot", "0,0.4", "--omega", "1.5,2.5")
    rm = hopper.return_map([0.01, 0.05], np.array([0.0, 0.4]), (1.5, 2.5), jobs=2)
    assert rm.to_json().encode() == expected
    assert rm.grid["omega"].tolist() == [1.5, 2.5]
    # y0 outermost, omega innermost.
    assert rm.y0.tolist() == [0.01] * 4 + [0.05] * 4
    assert rm.omega.tolist() == [1.5, 2.5] * 4
    ok = np.array([o == "ok" for o in rm.outcome])
    assert ok.any()
    assert np.all(np.isfinite(rm.y1[ok])) and np.all(np.isnan(rm.y1[~ok])) and np.all(np.isnan(rm.xdot1[~ok]))
    assert rm.gait.dtype == np.uint8 and set(rm.gait[ok].tolist()) <= {1, 2}
    rows = json.loads(rm.to_json())["rows"]
    assert [r["y1"] for r in rows if r["outcome"] == "ok"] == rm.y1[ok].tolist()


def test_sweep_equals_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    steps = ROOT / "examples" / "terrains" / "steps.toml"
    expected = _cli(hopper_bin, tmp_path, "sweep", "--omega", "1.5:2.5:0.5", "--cycles", "6", "--terrain", str(steps),
                    "--y0", "0.04", "--xdot", "0.1")
    sw = hopper.sweep([1.5, 2.0, 2.5], cycles=6, terrain=hopper.Terrain.from_toml(steps), y0=0.04, xdot0=0.1)
    assert sw.to_json().encode() == expected
    assert sw.cycles == 6 and sw.start == {"y0": 0.04, "xdot0": 0.1}
    assert sw.cycles_completed.dtype == np.int64 and len(sw.status) == 3
    if sw.best is not None:
        assert sw.best["omega"] in sw.omega.tolist()
    np.testing.assert_array_less(sw.gait1_fraction + sw.gait2_fraction, 1.0 + 1e-12)
    path = tmp_path / "s.json"
    sw.save(path)
    assert path.read_bytes() == expected


def test_fixed_points_equal_the_cli_bytes(tmp_path: Path, hopper_bin: Path) -> None:
    expected = _cli(hopper_bin, tmp_path, "fixed-points", "--omega", "2.5", "--y0", "0.04", "--xdot", "0.2")
    fp = hopper.fixed_points([2.5], [0.04], [0.2])
    assert fp.to_json().encode() == expected
    assert fp.starts.tolist() == [[0.04, 0.2]]
    for p in fp:
        assert p["jacobian"].shape == (2, 2) and p["eigenvalues"].dtype == np.complex128
        assert p["stable"] == bool(np.all(np.abs(p["eigenvalues"]) < 1))
    assert len(fp) == len(json.loads(fp.to_json())["rows"])


def test_analysis_argument_errors() -> None:
    with pytest.raises(ValueError, match="omega: no values"):
        hopper.return_map([0.03], [0.0], [])
    with pytest.raises(ValueError, match=r"y0\[1\] = NaN"):
        hopper.return_map([0.03, float("nan")], [0.0], [2.0])
    with pytest.raises(TypeError, match="xdot0"):
        hopper.return_map([0.03], "fast", [2.0])
    with pytest.raises(TypeError, match="omega"):
        hopper.return_map([0.03], [0.0], None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="jobs = 0"):
        hopper.return_map([0.03], [0.0], [2.0], jobs=0)
    with pytest.raises(ValueError, match="cycles = 0"):
        hopper.sweep([2.0], cycles=0)
    with pytest.raises(ValueError, match="omega"):
        hopper.sweep([-2.0], cycles=2)
    with pytest.raises(TypeError):
        hopper.sweep([2.0], robot="paper")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="xdot_starts: no values"):
        hopper.fixed_points([2.5], [0.04], [])


def test_documents_save_under_the_writers_rule(tmp_path: Path) -> None:
    """Document.save and _hopper.write_atomic (ServoLog.save's writer) keep the CLI's rule
    (issue 27): not over a file of another kind unless force, not while another writer holds
    the file's lock; a document of their own kind is rewritten; no lock file is left."""
    from hopper import _hopper

    sw = hopper.sweep([2.0], cycles=2)
    notes, sim, other = tmp_path / "notes.txt", tmp_path / "sim.json", tmp_path / "sw.json"
    notes.write_text("my notes\n")
    sim.write_text(hopper.simulate([2.7] * 2).to_json())
    hopper.sweep([2.5], cycles=2).save(other)
    before = {p: p.read_bytes() for p in (notes, sim)}
    with pytest.raises(FileExistsError, match=r"notes.txt.*hopper did not write.*force=True"):
        sw.save(notes)
    with pytest.raises(FileExistsError, match=r"sim.json.*hopper.sim/2"):
        sw.save(sim)
    with pytest.raises(FileExistsError, match=r"sim.json.*hopper.sim/2"):
        _hopper.write_atomic(sim, sw.to_json())
    assert {p: p.read_bytes() for p in (notes, sim)} == before
    sw.save(other)  # its own kind: rewritten
    assert other.read_text() == sw.to_json()
    sw.save(notes, force=True)
    assert notes.read_text() == sw.to_json()
    with pytest.raises(ValueError, match="no hopper schema tag"):
        _hopper.write_atomic(tmp_path / "x.json", '{"a": 1}')
    (tmp_path / ".sw.json.lock").write_text("")
    import fcntl

    with open(tmp_path / ".sw.json.lock") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(OSError, match="another hopper is writing it"):
            sw.save(other)
    (tmp_path / ".sw.json.lock").unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "sim.json", "sw.json"]
