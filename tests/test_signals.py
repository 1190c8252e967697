"""SIGINT and SIGTERM sent to `hatsim run` mid-run: one line on stderr, exit 130 or 143,
and --out exactly as it was before (no partial file, no hidden temporary folder)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hatsim.io.export import write_atomically

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

LONG_ROUTE = """
[truck]
preset = "generic_40t"
[route]
kind = "paper"
flat_lengths_m = 100000       # 306 km: the time series takes seconds to write
"""

SLOW_SETUP = '''
import time
from pathlib import Path
from hatsim.strategies import Strategy, StrategyData, register
from hatsim.strategies.builtin import NoAssist

@register
class SlowSetup(NoAssist):
    """A strategy whose set-up (inside simulate) says it started, then takes its time."""
    name = "slow_setup"

    def setup(self, ctx):
        Path(__file__).with_name("setup_started").touch()
        time.sleep(120)
        return super().setup(ctx)
'''


def _snapshot(folder: Path) -> dict:
    """Every entry under ``folder`` (hidden ones too) with its bytes."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _start(scenario: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hatsim.cli", "run", str(scenario),
                             "--out", str(out), "--no-figure"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(cond, proc: subprocess.Popen, what: str, limit_s: float = 600.0) -> None:
    t0 = time.monotonic()
    while not cond():
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {what}: {proc.returncode} {proc.stderr.read()}")
        if time.monotonic() - t0 > limit_s:
            proc.kill()
            pytest.fail(f"no {what} after {limit_s} s")
        time.sleep(0.01)


def _stop(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _writing(out: Path):
    """True once the run writes its outputs: its hidden folder in --out holds a file."""
    def cond():
        return any(p.is_file() for d in out.glob(".hatsim-*") for p in d.iterdir())
    return cond


@pytest.mark.parametrize("sig, status, name", [(signal.SIGINT, 130, "SIGINT"),
                                               (signal.SIGTERM, 143, "SIGTERM")])
def test_signal_while_writing_leaves_out_as_it_was(tmp_path, sig, status, name):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG_ROUTE)
    out = tmp_path / "out"
    out.mkdir()
    (out / "kpis.json").write_text('{"an": "earlier run"}\n')     # replaced by a whole run
    (out / "notes.txt").write_text("the user's own file\n")
    before = _snapshot(out)
    proc = _start(scenario, out)
    _wait_for(_writing(out), proc, "outputs being written")
    code, err = _stop(proc, sig)
    assert code == status
    assert err.splitlines() == [f"hatsim: interrupted by {name} (nothing half-written is left)"]
    assert _snapshot(out) == before


def test_sigint_while_writing_into_a_new_folder_removes_it(tmp_path):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG_ROUTE)
    out = tmp_path / "new" / "out"            # neither folder exists yet
    proc = _start(scenario, out)
    _wait_for(_writing(out), proc, "outputs being written")
    code, err = _stop(proc, signal.SIGINT)
    assert code == 130 and len(err.splitlines()) == 1
    assert sorted(os.listdir(tmp_path)) == ["long.toml"]


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_the_simulation(tmp_path, sig, status):
    (tmp_path / "slow.py").write_text(SLOW_SETUP)
    scenario = tmp_path / "s.toml"
    scenario.write_text('[strategy]\nname = "slow_setup"\nmodule = "slow.py"\n')
    out = tmp_path / "out"
    proc = _start(scenario, out)
    _wait_for((tmp_path / "setup_started").exists, proc, "the simulation")
    code, err = _stop(proc, sig)
    assert code == status
    assert len(err.splitlines()) == 1 and err.startswith("hatsim: interrupted by SIG")
    assert not out.exists()


class _Boom(Exception):
    pass


def test_a_failing_writer_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a\n")
    before = _snapshot(out)

    def fail(p):
        p.write_text("half")
        raise _Boom()

    with pytest.raises(_Boom):
        write_atomically(out, {"a.txt": lambda p: p.write_text("new a\n"), "b.txt": fail})
    assert _snapshot(out) == before
    with pytest.raises(_Boom):
        write_atomically(tmp_path / "fresh" / "deeper", {"b.txt": fail})
    assert not (tmp_path / "fresh").exists()


def test_a_signal_held_during_the_moves_undoes_them(tmp_path, monkeypatch):
    """A signal that arrives while the finished files are moved into place is acted on once
    they are moved, and the moves are undone first: the folder as it was."""
    import hatsim.io.export as export

    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a\n")
    before = _snapshot(out)
    real = export._move_into_place

    def move_then_signal(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)       # held: nothing happens yet
        return real(*args, **kwargs)

    monkeypatch.setattr(export, "_move_into_place", move_then_signal)
    with pytest.raises(KeyboardInterrupt):
        write_atomically(out, {"a.txt": lambda p: p.write_text("new a\n"),
                               "b.txt": lambda p: p.write_text("b\n")})
    assert _snapshot(out) == before
    # without a signal the same call replaces a.txt and adds b.txt
    monkeypatch.setattr(export, "_move_into_place", real)
    write_atomically(out, {"a.txt": lambda p: p.write_text("new a\n"),
                           "b.txt": lambda p: p.write_text("b\n")})
    assert _snapshot(out) == {"a.txt": b"new a\n", "b.txt": b"b\n"}
