"""The progress bar: on a terminal only, never when stderr is piped or with --quiet."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys

import pytest

from hatsim.progress import Phases, wanted

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")

SCENARIO = """
[truck]
preset = "generic_40t"
[route]
kind = "paper"
flat_lengths_m = 500
ramp_length_m = 1000
"""


def test_wanted_only_on_a_terminal(tmp_path):
    with open(tmp_path / "f", "w") as f:
        assert not wanted(stream=f)
    r, w = os.pipe()
    with os.fdopen(w, "w") as pipe:
        assert not wanted(stream=pipe)
    os.close(r)
    master, slave = pty.openpty()
    with os.fdopen(slave, "w") as tty:
        assert wanted(stream=tty)
        assert not wanted(quiet=True, stream=tty)
    os.close(master)


def test_a_disabled_bar_imports_nothing_and_draws_nothing(capfd):
    sys.modules.pop("rich.progress", None)
    with Phases(3, enabled=False, delay_s=0.0) as ph:
        ph.start("a")
        ph.add(2)
        ph.start("b")
    assert "rich.progress" not in sys.modules
    assert capfd.readouterr().err == ""


def _run(tmp_path, *extra, terminal: bool) -> tuple[int, bytes]:
    """`hatsim run` with stderr on a pseudo-terminal or a pipe; what stderr received."""
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    return _hatsim(["run", str(sc), "--out", str(tmp_path / "o"), "--no-figure", *extra],
                   terminal=terminal)


def _hatsim(cli_args: list[str], terminal: bool) -> tuple[int, bytes]:
    """`hatsim CLI_ARGS` with stderr on a pseudo-terminal or a pipe; what stderr received."""
    args = [sys.executable, "-m", "hatsim.cli", *cli_args]
    env = dict(os.environ, HATSIM_PROGRESS_DELAY_S="0")      # the bar from the start
    if not terminal:
        p = subprocess.run(args, capture_output=True, env=env, timeout=600)
        return p.returncode, p.stderr
    master, slave = pty.openpty()
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    got = b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.1)
        if ready:
            try:
                chunk = os.read(master, 1 << 16)
            except OSError:           # the child closed the terminal
                break
            if not chunk:
                break
            got += chunk
        elif p.poll() is not None:
            break
    os.close(master)
    return p.wait(timeout=600), got


def test_bar_on_a_terminal(tmp_path):
    code, err = _run(tmp_path, terminal=True)
    assert code == 0
    # the bar is drawn with a phase's name; which phases a redraw catches depends on how
    # fast the run is, so no particular one is required
    assert b"hatsim: " in err and "\u2501".encode() in err
    assert any(p in err for p in (b"reading the scenario", b"simulating", b"writing "))


def test_no_bar_when_piped_or_quiet(tmp_path):
    code, err = _run(tmp_path, terminal=False)
    assert code == 0 and err == b""
    code, err = _run(tmp_path, "--quiet", terminal=True)
    assert code == 0 and b"hatsim:" not in err and b"\x1b[" not in err


def _vecto_args(vecto_dir, *extra) -> list[str]:
    return ["vecto", str(vecto_dir / "40t_truck" / "40t_Long_Haul_Truck.vecto"), "--cycle",
            str(vecto_dir / "cycles" / "Regional_Delivery.vdri"), "--loading", "reference",
            *extra]


def test_vecto_shows_the_same_bar_on_a_terminal(vecto_dir):
    code, err = _hatsim(_vecto_args(vecto_dir), terminal=True)
    assert code == 0
    assert b"hatsim: " in err and "\u2501".encode() in err
    assert any(p in err for p in (b"reading the job and the cycle", b"simulating"))


def test_vecto_has_no_bar_when_piped_or_quiet(vecto_dir):
    code, err = _hatsim(_vecto_args(vecto_dir), terminal=False)
    assert code == 0 and err == b""
    code, err = _hatsim(_vecto_args(vecto_dir, "--quiet"), terminal=True)
    assert code == 0 and b"hatsim:" not in err and b"\x1b[" not in err
