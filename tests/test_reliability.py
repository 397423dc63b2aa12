"""Hostile input and signals, tried as a user would: the installed ``cbv`` program in a
subprocess. Whatever happens, one line on stderr, the documented status, no
traceback, no raw warning, and result folders whole or absent."""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

CBV = str(Path(sys.executable).parent / "cbv")


def _env(fmu_dir: Path | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "CBV_TRACEBACK"}
    if fmu_dir is not None:
        env["CBV_FMU_DIR"] = str(fmu_dir)
    return env


def _cbv(*args: str, env=None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([CBV, *args], capture_output=True, text=True, timeout=timeout,
                          env=_env() if env is None else env)


def _one_line(stderr: str, start: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith(start), stderr
    assert "Traceback" not in stderr and "Warning:" not in stderr
    return lines[0]


def _leftovers(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.glob(f".{name}.*"))


# --- signals --------------------------------------------------------------------------

def test_sigint_at_twenty_moments_of_a_co_simulation_run(fmu_dir, tmp_path):
    args = ["run", "/dev/null", "--set", "simulation.stop_time=1.0"]
    env = _env(fmu_dir)
    times = []
    for attempt in range(2):  # the first may be slower (caches): the faster one counts
        whole = tmp_path / f"whole{attempt}"
        start = time.perf_counter()
        reference = subprocess.Popen([CBV, *args, "--out", str(whole), "-q"], env=env)
        while not whole.exists() and reference.poll() is None:
            time.sleep(0.01)
        times.append(time.perf_counter() - start)  # when the results were all there
        assert reference.wait(timeout=120) == 0
    written = min(times)
    # From start-up (imports, FMUs) through stepping to writing the files and plots,
    # short of the end (one run's length varies from the next by some percent) and of
    # the interpreter's own first tenth of a second, before any code of ours runs.
    for k, moment in enumerate(np.linspace(0.08, 0.8, 20) * written):
        out = tmp_path / f"o{k}"
        process = subprocess.Popen([CBV, *args, "--out", str(out), "-q"], env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(moment)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=120)
        assert process.returncode == 130, (k, moment, process.returncode, err)
        assert _one_line(err, "cbv: interrupted"), err
        assert not out.exists(), (k, moment)
        assert _leftovers(tmp_path, out.name) == [], (k, moment)


def test_sigterm_ends_a_run_as_ctrl_c_does(fmu_dir, tmp_path):
    out = tmp_path / "o"
    process = subprocess.Popen([CBV, "run", "/dev/null", "--set", "simulation.stop_time=60",
                                "--out", str(out), "-q"], env=_env(fmu_dir),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8.0)  # well into the stepping, also on a loaded machine
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130
    assert _one_line(err, "cbv: interrupted at t = ")
    assert not out.exists()


KILLER = """
import os, signal, sys
real, calls = os.rename, [0]
def rename(src, dst, *a, **k):
    calls[0] += 1
    if calls[0] == {k} and {before}:
        os.kill(os.getpid(), signal.SIGKILL)
    real(src, dst, *a, **k)
    if calls[0] == {k} and not {before}:
        os.kill(os.getpid(), signal.SIGKILL)
os.rename = rename
sys.argv = ["cbv", *{args!r}]
from cbv_cosim.entry import main
main()
"""


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _run_args(out: Path, speed: float) -> list[str]:
    return ["run", "/dev/null", "--out", str(out), "--no-plots", "-q", "--set",
            "coupling.method=monolithic", "--set", "simulation.stop_time=0.2",
            "--set", "tire.model=NSST", "--set", f"vehicle.speed={speed}"]


@pytest.mark.parametrize("earlier", [False, True])
@pytest.mark.parametrize("k, before", [(1, True), (1, False), (2, True), (2, False),
                                       (3, True)])
def test_a_kill_at_any_rename_leaves_a_whole_run_or_none(tmp_path, earlier, k, before):
    new_ref, old_ref = tmp_path / "new_ref", tmp_path / "old_ref"
    assert _cbv(*_run_args(new_ref, 5.0)).returncode == 0
    assert _cbv(*_run_args(old_ref, 7.0)).returncode == 0
    out = tmp_path / "O"
    if earlier:
        shutil.copytree(old_ref, out)
    code = KILLER.format(k=k, before=before, args=_run_args(out, 5.0))
    killed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=300, env=_env())
    if killed.returncode == 0:  # fewer renames than k: the run went through
        assert _files(out).keys() == _files(new_ref).keys()
    else:
        assert killed.returncode == -signal.SIGKILL, killed.stderr
    if out.exists():
        seen = _files(out)
        whole_old = earlier and seen == _files(old_ref)
        whole_new = (seen.keys() == _files(new_ref).keys()
                     and seen["timeseries.csv"] == _files(new_ref)["timeseries.csv"])
        assert whole_old or whole_new, sorted(seen)
    # The next run into the same place cleans up what the kill left.
    again = _cbv(*_run_args(out, 5.0))
    assert again.returncode == 0, again.stderr
    assert _files(out)["timeseries.csv"] == _files(new_ref)["timeseries.csv"]
    assert _leftovers(tmp_path, "O") == []


def test_files_of_the_user_in_the_folder_are_kept(tmp_path):
    out = tmp_path / "O"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    assert _cbv(*_run_args(out, 5.0)).returncode == 0
    assert (out / "notes.txt").read_text() == "mine\n"
    assert (out / "timeseries.csv").is_file()


# --- hostile input: exit 2, one line naming the file or key, nothing written -------------

def test_a_scenario_that_is_not_utf8(tmp_path):
    for name, data in (("g.toml", bytes(range(256)) * 16),
                       ("u16.toml", "[vehicle]\nspeed = 5\n".encode("utf-16"))):
        path = tmp_path / name
        path.write_bytes(data)
        run = _cbv("run", str(path), "--out", str(tmp_path / "o"))
        assert run.returncode == 2
        line = _one_line(run.stderr, "cbv: error: ")
        assert str(path) in line and "not UTF-8" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("setting, key", [
    ("simulation.dt=5e-324", "simulation.dt"),
    ("simulation.dt=1e-9", "simulation.dt"),
    ("simulation.stop_time=1e7", "simulation.stop_time"),
    ("road.dx=1e-12", "road.dx"),
    ("road.n_harmonics=1000000000", "road.n_harmonics"),
    ("tire.n_springs=2000000000", "tire.n_springs"),
    ("bridge.modes=100000", "bridge.modes"),
])
def test_a_run_too_large_for_the_machine_is_refused_before_it_starts(tmp_path, setting, key):
    start = time.perf_counter()
    run = _cbv("run", "/dev/null", "--set", setting, "--out", str(tmp_path / "o"))
    assert run.returncode == 2
    line = _one_line(run.stderr, "cbv: error: ")
    assert line.startswith(f"cbv: error: {key} = "), line
    assert time.perf_counter() - start < 30  # refused, not tried
    assert not (tmp_path / "o").exists()


def test_a_long_run_says_how_long_and_shows_progress_on_a_terminal(fmu_dir, tmp_path):
    import pty

    primary, secondary = pty.openpty()
    process = subprocess.Popen([CBV, "run", "/dev/null", "--set", "simulation.dt=2e-7",
                                "--out", str(tmp_path / "o")], env=_env(fmu_dir),
                               stdout=secondary, stderr=secondary)
    os.close(secondary)
    seen, start, bar_at = b"", time.perf_counter(), None
    try:
        while time.perf_counter() - start < 30 and bar_at is None:
            ready, _, _ = select.select([primary], [], [], 0.5)
            if not ready:
                continue
            try:
                seen += os.read(primary, 4096)
            except OSError:
                break
            if b"step/s" in seen or b"steps/s" in seen or b"s/step" in seen:
                bar_at = time.perf_counter() - start
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=60)
        os.close(primary)
    text = seen.decode("utf-8", "replace")
    assert "25000000 steps, about" in text and "(estimate)" in text, text
    assert bar_at is not None, text
    # Announced before stepping; the bar within two seconds of the first steps
    # (start-up here, imports and the road, takes about two seconds more).
    assert bar_at < 6.0, bar_at
    assert process.returncode == 130


def test_numerical_trouble_and_warnings_are_one_line(tmp_path):
    header_only = tmp_path / "empty.csv"
    header_only.write_text("x,z\n")
    run = _cbv("run", "/dev/null", "--set", "road.type=file", "--set",
               f"road.file={header_only}", "--out", str(tmp_path / "o"))
    assert run.returncode == 2
    assert "has no data rows" in _one_line(run.stderr, "cbv: error: ")

    huge = tmp_path / "huge.csv"
    huge.write_text("x,z\n-2,0\n1,1e300\n30,0\n")
    run = _cbv("run", "/dev/null", "--set", "road.type=file", "--set", f"road.file={huge}",
               "--set", "coupling.method=monolithic", "--out", str(tmp_path / "o"))
    assert run.returncode == 1  # a run error with the time, not numpy's warnings
    assert "t = " in _one_line(run.stderr, "cbv: error: ")
    assert not (tmp_path / "o").exists()

    scenario = tmp_path / "loose.toml"
    scenario.write_text(textwrap.dedent("""
        [simulation]
        stop_time = 0.05
        [coupling]
        max_iterations = 1
        accept_unconverged = true
    """))
    run = _cbv("run", str(scenario), "--out", str(tmp_path / "w"), "-q", "--no-plots",
               env=_env())
    assert run.returncode == 0, run.stderr
    assert "accepted without convergence" in _one_line(run.stderr, "cbv: warning: ")


def test_a_damaged_cached_fmu_is_rebuilt_with_one_line(fmu_dir, tmp_path):
    cache = tmp_path / "cache"
    shutil.copytree(fmu_dir, cache)
    damaged = cache / "VehicleTire.fmu"
    with zipfile.ZipFile(fmu_dir / "VehicleTire.fmu") as src, \
            zipfile.ZipFile(damaged, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith("vehicle_tire/vehicle.py"):
                data = data.replace(b"def step(", b"def broken_step(", 1)
            dst.writestr(item, data)
    out = tmp_path / "o"
    run = _cbv("run", "/dev/null", "--set", "simulation.stop_time=0.05", "--out", str(out),
               "-q", "--no-plots", env=_env(cache))
    assert run.returncode == 0, run.stderr
    line = _one_line(run.stderr, "cbv: warning: ")
    assert "VehicleTire.fmu" in line and str(cache) in line and "rebuilding" in line
    assert (out / "timeseries.csv").is_file()


def test_an_fmu_given_that_cannot_be_loaded_is_one_line_naming_it(fmu_dir, tmp_path):
    given = tmp_path / "given"
    shutil.copytree(fmu_dir, given)
    (given / "Bridge.fmu").write_bytes(b"PK\x05\x06" + bytes(18))  # an empty zip
    run = _cbv("run", "/dev/null", "--set", "simulation.stop_time=0.05", "--fmu-dir",
               str(given), "--out", str(tmp_path / "o"))
    assert run.returncode == 2
    assert str(given / "Bridge.fmu") in _one_line(run.stderr, "cbv: error: ")
    assert not (tmp_path / "o").exists()


def test_an_unwritable_out_is_found_before_the_run(tmp_path):
    start = time.perf_counter()
    run = _cbv("run", "/dev/null", "--out", "/proc/x")
    assert run.returncode == 2
    line = _one_line(run.stderr, "cbv: error: ")
    assert "--out /proc/x" in line and ".partial" not in line
    assert time.perf_counter() - start < 20  # before the 5 s run, not after it
    blocker = tmp_path / "file"
    blocker.write_text("")
    run = _cbv("run", "/dev/null", "--out", str(blocker))
    assert run.returncode == 2
    assert str(blocker) in _one_line(run.stderr, "cbv: error: ")
